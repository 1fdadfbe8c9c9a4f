"""Input as actions (move, run, jab, wave, camera), from the keyboard or from a script.

Keys map to actions (``KEY_ACTIONS``); an :class:`InputState` holds the actions held now and those pressed
since the last update. A :class:`ScriptedInput` component plays a script such as
``"hold W 2.0; tap J; hold W+Shift 1.5; wait 1"`` into an InputState, one fixed step at a time, so tests and
headless runs drive the game exactly as a player's keys would. ``walk-to X Z`` and ``run-to X Z`` (world cm)
steer the player to a point on the ground: the command ends when it is within 20 cm, or gives up after its
seconds (``walk-to 300 -200 15``; 30 by default), which the log's events say (``arrived``, ``gave_up``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from engine.errors import EngineError
from engine.formats.commands import command_lines
from engine.scene.component import Component

KEY_ACTIONS = {"W": "forward", "UP": "forward", "S": "back", "DOWN": "back", "A": "left", "LEFT": "left",
               "D": "right", "RIGHT": "right", "SHIFT": "run", "J": "jab", "E": "wave"}
ACTIONS = ("forward", "back", "left", "right", "run", "jab", "wave")


@dataclass
class InputState:
    """Actions held, and actions pressed since the last :meth:`consume` (a tap lasts one update)."""

    held: set[str] = field(default_factory=set)
    pressed: set[str] = field(default_factory=set)
    goal: tuple[float, float] | None = None  # walk-to / run-to: a point on the ground (x, z) to steer to
    goal_run: bool = False
    arrived: bool = False
    events: list[str] = field(default_factory=list)  # what the script saw happen, for the log
    morphs: list[tuple[str, float, str]] = field(default_factory=list)  # morph target weights to set (name, w, where)
    ragdolls: list[tuple[str, str]] = field(default_factory=list)  # characters to knock down (name, where)

    def press(self, action: str) -> None:
        self.pressed.add(action)

    def move(self) -> tuple[float, float]:
        """The move stick: (right, forward), each -1, 0 or 1."""
        h = self.held
        return float(("right" in h) - ("left" in h)), float(("forward" in h) - ("back" in h))

    def consume(self, action: str) -> bool:
        """Whether ``action`` was pressed, forgetting the press."""
        if action in self.pressed:
            self.pressed.discard(action)
            return True
        return False


@dataclass
class Command:
    verb: str          # hold, tap, wait, walk-to, run-to or morph
    actions: frozenset[str]
    seconds: float
    target: tuple[float, float] | None = None
    morph: tuple[str, float] | None = None  # morph: the player's target and its weight
    name: str | None = None  # ragdoll: the character (as the log names it)
    where: str = ""    # the script and command, for an error line


GOAL_TIMEOUT = 30.0
EXPECTED = ("expected 'hold KEYS SECONDS', 'tap KEYS', 'wait SECONDS', 'walk-to X Z [SECONDS]', 'run-to X Z [SECONDS]' "
            "'morph NAME WEIGHT' or 'ragdoll NAME'")


def _number(where: str, word: str, what: str, low: float, high: float) -> float:
    try:
        value = float(word)
    except ValueError:
        value = float("nan")
    if not low <= value <= high:
        raise EngineError(f"{where}: expected {what} from {low:g} to {high:g}, got {word!r}")
    return value


def parse_script(text: str, source: str = "--input") -> list[Command]:
    """Commands separated by ``;`` or new lines: ``hold KEYS SECONDS``, ``tap KEYS``, ``wait SECONDS``;
    ``walk-to X Z [SECONDS]``, ``run-to X Z [SECONDS]``; KEYS joined by ``+`` (W, A, S, D, arrows, Shift, J, E);
    ``morph NAME WEIGHT`` sets the player's morph target NAME (at once, as a tap); ``ragdoll NAME`` knocks the
    character NAME (as the log names it) down, in a scene with physics. ``#`` starts a comment."""
    out = []
    for words, where in command_lines(text, source):
        verb = words[0].lower()
        if verb == "morph":
            if len(words) != 3:
                raise EngineError(f"{where}: expected 'morph NAME WEIGHT' (a target of the player's mesh)")
            weight = _number(where, words[2], "a morph target weight", -10.0, 10.0)
            out.append(Command(verb, frozenset(), 0.0, morph=(words[1], weight), where=where))
            continue
        if verb == "ragdoll":
            if len(words) != 2:
                raise EngineError(f"{where}: expected 'ragdoll NAME' (a character as the log names it)")
            out.append(Command(verb, frozenset(), 0.0, name=words[1], where=where))
            continue
        if verb in ("walk-to", "run-to"):
            if len(words) not in (3, 4):
                raise EngineError(f"{where}: {EXPECTED}")
            x, z = (_number(where, w, "a position in cm", -1e5, 1e5) for w in words[1:3])
            seconds = _number(where, words[3], "a number of seconds", 0, 3600) if len(words) == 4 else GOAL_TIMEOUT
            out.append(Command(verb, frozenset(), seconds, (x, z)))
            continue
        shape = {"hold": 3, "tap": 2, "wait": 2}.get(verb)
        if shape is None or len(words) != shape:
            raise EngineError(f"{where}: {EXPECTED}")
        actions: frozenset[str] = frozenset()
        if verb != "wait":
            keys = words[1].upper().split("+")
            unknown = [k for k in keys if k not in KEY_ACTIONS]
            if unknown:
                raise EngineError(f"{where}: unknown key {unknown[0]!r}; keys are {', '.join(KEY_ACTIONS)}")
            actions = frozenset(KEY_ACTIONS[k] for k in keys)
        seconds = 0.0
        if verb != "tap":
            try:
                seconds = float(words[-1])
            except ValueError:
                seconds = -1.0
            if not 0 <= seconds <= 3600:
                raise EngineError(f"{where}: expected a number of seconds from 0 to 3600, got {words[-1]!r}")
        out.append(Command(verb, actions, seconds))
    return out


def read_script(path: str | Path) -> list[Command]:
    """The commands of a script file (UTF-8 text, one command a line, as :func:`parse_script` reads them)."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise EngineError(f"{path}: cannot read the script ({exc.strerror or exc})") from None
    try:
        text = data.removeprefix(b"\xef\xbb\xbf").decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise EngineError(f"{path}:line {line}: an input script is UTF-8 text (hold KEYS S / tap KEYS / wait S); "
                          f"byte {exc.start} ({data[exc.start]:#04x}) is not") from None
    return parse_script(text, str(path))


class ScriptedInput(Component):
    """Plays commands into ``state``: a hold keeps its actions held for its seconds, a tap presses once."""

    def __init__(self, state: InputState, commands: list[Command]):
        self.state, self.commands = state, list(commands)
        self.index, self.elapsed = 0, 0.0

    @property
    def finished(self) -> bool:
        return self.index >= len(self.commands)

    def update(self, dt: float) -> None:
        self.state.held.clear()
        while not self.finished:
            command = self.commands[self.index]
            if command.verb == "morph":
                self.state.morphs.append((*command.morph, command.where))
                self.index += 1
                continue
            if command.verb == "ragdoll":
                self.state.ragdolls.append((command.name, command.where))
                self.index += 1
                continue
            if command.verb == "tap":
                for action in command.actions:
                    self.state.press(action)
                self.index += 1
                continue
            if command.target is not None:
                if self.elapsed == 0.0:
                    self.state.goal, self.state.goal_run = command.target, command.verb == "run-to"
                    self.state.arrived = False
                if self.state.arrived or self.elapsed >= command.seconds - 1e-9:
                    if not self.state.arrived:
                        self.state.events.append("gave_up")
                    else:
                        self.state.events.append("arrived")
                    self.state.goal, self.state.arrived = None, False
                    self.index, self.elapsed = self.index + 1, 0.0
                    continue
                self.elapsed += dt
                return
            if self.elapsed < command.seconds - 1e-9:
                if command.verb == "hold":
                    self.state.held |= command.actions
                self.elapsed += dt
                return
            self.index, self.elapsed = self.index + 1, 0.0


class ClickOrDrag:
    """A left press is a click (the jab) unless the pointer moves more than ``slop`` pixels before the release: then
    it is a drag (the orbit), and the press is no click at all."""

    def __init__(self, slop: float = 4.0):
        self.slop = slop
        self.down, self.dragging, self.travel = False, False, 0.0

    def press(self) -> None:
        self.down, self.dragging, self.travel = True, False, 0.0

    def drag(self, dx: float, dy: float) -> bool:
        """The pointer moved with the button down; whether this is (now) a drag, to orbit by."""
        if self.down:
            self.travel += float(np.hypot(dx, dy))
            self.dragging = self.dragging or self.travel > self.slop
        return self.dragging

    def release(self) -> bool:
        """The button came up; whether that was a click."""
        click = self.down and not self.dragging
        self.down, self.dragging = False, False
        return click
