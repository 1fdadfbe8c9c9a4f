"""Who wrote a file: the name and student number in its header comments, in the forms students write them.

``# Name: Ada``, ``# Student: Alice, student number 12345678``, ``# Author: Bob 1234567``,
``# name = Ada Student   student no. 20231234``, ``# Student ID: s1234567``: a name after ``Name``, ``Student``
or ``Author``; a number after ``student number`` / ``no.`` / ``id`` / ``#``, or on the name's own line.
"""

from __future__ import annotations

import re

HEAD_LINES = 15  # the header is the file's first lines
NAME = re.compile(r"#.*?\b(?:name|student|author)\s*[:=]\s*([^\W\d][^,#\n\d(<\[]*)", re.I)
NUMBER = re.compile(r"#.*\bstudent\s*(?:number|no\.?|id|#)\s*[:=#]?\s*([A-Za-z]?\d[\w-]*)", re.I)
NUMBER_ON_NAME_LINE = re.compile(r"#.*?\b(?:name|student|author)\s*[:=][^\n\d]*?\b([A-Za-z]?\d{4,}[\w-]*)", re.I)
NUMBER_WORDS = re.compile(r"\s*\b(?:student\s*)?(?:number|no\.?|id)\s*$", re.I)


def header(text: str) -> str:
    return "\n".join(text.splitlines()[:HEAD_LINES])


def name_and_number(text: str) -> tuple[str, str]:
    """The student's name and number from ``text``'s header ("" for what is not there)."""
    head = header(text)
    name = NAME.search(head)
    number = NUMBER.search(head) or NUMBER_ON_NAME_LINE.search(head)
    said = NUMBER_WORDS.sub("", name.group(1)).strip(" \t,;:-") if name else ""
    return said, (number.group(1) if number else "")
