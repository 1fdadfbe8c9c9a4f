"""Converters from modern files into the lab's OBJ + weights XML + HTR."""
