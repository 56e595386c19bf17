"""The text of a G-code program, for the reader ``cnc_gym.shop.gcode``: its lines (``lines``:
a path, a string or a list), a line's comments (``strip``) and its words (``words``): a
letter (or LinuxCNC's polar ``@`` / ``^``) and a number, with or without spaces between them
(``Z 10``, ``X - 5``).

Numbers only. RS274NGC expressions -- ``[ ... ]`` and the unary operations ``SIN[...]``,
``SQRT[...]``, ... (NIST RS274NGC v3, NISTIR 6556, "Expressions and Binary Operations",
"Unary Operation Value") -- and parameters ``#`` are refused, naming the line and the word:
they are an interpreter's work, issue 28 allows them only through a real interpreter library
(never a hand-written one), and no interpreter library fits (docs/gcode.md).
"""

from __future__ import annotations

import re
from pathlib import Path

#: Words whose |value| exceeds this are refused (no program coordinate, feed or speed is near it).
MAX_WORD = 1e7
_NUMBER = re.compile(r"([+-]?)\s*(\d+\.?\d*|\.\d+)")
#: What follows a word's letter when its value is an expression: a bracket, or a name before one.
_EXPRESSION = re.compile(r"[+-]?\s*(?:[A-Za-z]+\s*)?\[")
_PARAMETER = re.compile(r"[+-]?\s*#")
_PARAMETERS = "parameters (#1, #<name>) are not supported: cnc-gym reads numbers only"
_EXPRESSIONS = ("expressions ([...], SIN[...]) are not supported: cnc-gym reads numbers only -- RS274NGC "
                "expressions need an interpreter, and no interpreter library fits (docs/gcode.md)")
_NOT_A_WORD = "not a G-code word (a letter and a number)"


def _is_file(text: str) -> bool:
    try:
        return len(text) < 4096 and Path(text).is_file()
    except (OSError, ValueError):
        return False


def lines(source) -> tuple[list[str], str | None]:
    if isinstance(source, Path) or (isinstance(source, str) and "\n" not in source and (_is_file(source) or source.strip()
                                    .lower().endswith((".nc", ".gcode", ".ngc", ".tap", ".cnc", ".txt")))):
        path = Path(source)
        if not path.is_file():
            raise ValueError(f"source: no G-code file {str(path)!r}")
        try:
            return path.read_text().splitlines(), path.stem
        except UnicodeDecodeError as err:
            raise ValueError(f"source: {path.name} is not a text file ({err.reason})") from None
    if isinstance(source, str):
        return source.splitlines(), None
    if isinstance(source, (list, tuple)) and all(isinstance(s, str) for s in source):
        return [s.rstrip("\n") for s in source], None
    raise ValueError(f"source must be a path, a G-code string or a list of lines, got {type(source).__name__}")


def strip(text: str, where: str) -> tuple[str, str]:
    """(the line without its comments, the text of its first ``( )`` comment)."""
    out, depth, comment, comments = [], 0, [], []
    for ch in text:
        if ch == ";" and depth == 0:
            break
        if ch == "(":
            if depth:
                raise ValueError(f"{where}: nested comment '('")
            depth = 1
        elif ch == ")":
            if not depth:
                raise ValueError(f"{where}: ')' without '('")
            depth = 0
            comments.append("".join(comment))
            comment = []
        elif depth:
            comment.append(ch)
        else:
            out.append(ch)
    if depth:
        raise ValueError(f"{where}: comment '(' not closed")
    return "".join(out), (comments[0].strip() if comments else "")


def _bracketed(body: str, pos: int) -> int:
    """Where the bracket opened at ``body[pos]`` closes (past its ``]``; the line's end if never)."""
    depth = 0
    for i in range(pos, len(body)):
        depth += {"[": 1, "]": -1}.get(body[i], 0)
        if depth == 0:
            return i + 1
    return len(body)


def words(text: str, where: str) -> list[tuple[str, float, str]]:
    """[(LETTER, value, text)] of a comment-free line (the letter ``@`` or ``^`` for LinuxCNC's
    polar words); anything else -- an expression or a parameter included -- is refused."""
    body = text.strip()
    out, pos = [], 0
    while pos < len(body):
        if body[pos].isspace():
            pos += 1
            continue
        start, letter = pos, body[pos].upper()
        if not (letter.isalpha() or letter in "@^"):
            raise ValueError(f"{where}: {body[start:start + 12]!r}: {_PARAMETERS if letter == '#' else _NOT_A_WORD}")
        pos += 1
        while pos < len(body) and body[pos].isspace():
            pos += 1
        expression = _EXPRESSION.match(body, pos)
        if expression is not None:
            word = body[start:_bracketed(body, expression.end() - 1)]
            raise ValueError(f"{where}: {word!r}: {_PARAMETERS if '#' in word else _EXPRESSIONS}")
        if _PARAMETER.match(body, pos):
            raise ValueError(f"{where}: {body[start:start + 12]!r}: {_PARAMETERS}")
        number = _NUMBER.match(body, pos)
        if number is None:
            raise ValueError(f"{where}: {body[start:start + 12]!r}: {_NOT_A_WORD}")
        pos = number.end()
        word = letter + number.group(1) + number.group(2)
        value = float(word[1:])
        if abs(value) > MAX_WORD:
            raise ValueError(f"{where}: {word}: out of range (|value| > {MAX_WORD:g})")
        out.append((letter, value, word))
    return out
