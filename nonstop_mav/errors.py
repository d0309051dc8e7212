"""Errors that reach the user as one clear line each and exit code 2, never a traceback."""

from __future__ import annotations


class InputError(Exception):
    """Bad input: each entry of `lines` names the field or cause and the reason."""

    def __init__(self, lines: str | list[str]):
        self.lines = [lines] if isinstance(lines, str) else list(lines)
        super().__init__("\n".join(self.lines))
