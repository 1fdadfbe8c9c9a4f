"""The runnable demo: ``python -m game``."""
