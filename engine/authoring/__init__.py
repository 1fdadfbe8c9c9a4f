"""Tools that make assets: the project's own sample character."""
