"""The text of a G-code program, for the reader ``cnc_gym.shop.gcode``: its lines (``lines``:
a path, a string or a list), a line's comments (``strip``) and its words (``words``): a
letter (or LinuxCNC's polar ``@`` / ``^``) and a real value -- a number, or an RS274NGC
expression of numbers only.

An expression is ``[ ... ]`` (NIST RS274NGC v3, NISTIR 6556, "Expressions and Binary
Operations", "Unary Operation Value"; the LinuxCNC reference "Numbers, Parameters and
Expressions"): numbers, nested brackets, the binary operators ``**``; ``* / MOD``; ``+ -``;
``EQ NE GT GE LT LE``; ``AND OR XOR`` (that precedence, left to right within a level, as
LinuxCNC's ``precedence()`` and ``read_real_expression``; ``MOD`` non-negative and ``ROUND``
half away from zero as its ``execute_binary1`` / ``execute_unary``), and the unary operations ``ABS ACOS ASIN ATAN COS EXP FIX FUP LN
ROUND SIN SQRT TAN`` of a bracketed value (angles in degrees; ``ATAN[y]/[x]`` the two-argument
arc tangent). A word's value may itself be a unary operation (``X SIN[30]``) and a sign may
precede a bracket. Parameters ``#`` are refused: with no interpreter to keep them, only
values fixed in the text are evaluated. Math errors (a division by zero, ``SQRT`` of a
negative, ...) are refused naming the line.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

#: Words whose |value| exceeds this are refused (no program coordinate, feed or speed is near it).
MAX_WORD = 1e7
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)")
_OPERATORS = (("**", 6), ("*", 5), ("/", 5), ("MOD", 5), ("+", 4), ("-", 4), ("EQ", 3), ("NE", 3), ("GT", 3),
              ("GE", 3), ("LT", 3), ("LE", 3), ("AND", 2), ("OR", 2), ("XOR", 2))
#: Brackets nested deeper than this are refused.
MAX_DEPTH = 32
_PARAMETERS = "parameters (#1, #<name>) are not supported: only numbers and expressions of numbers are read"
_UNARY = ("ABS", "ACOS", "ASIN", "ATAN", "COS", "EXP", "FIX", "FUP", "LN", "ROUND", "SIN", "SQRT", "TAN")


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


class _Reader:
    """A cursor over one comment-free line (upper case; spaces inside an expression ignored)."""

    def __init__(self, text: str, where: str) -> None:
        self.orig, self.text, self.pos, self.where, self.depth, self.start = text, text.upper(), 0, where, 0, 0

    def skip(self) -> None:
        while self.pos < len(self.text) and self.text[self.pos].isspace():
            self.pos += 1

    def peek(self, token: str) -> bool:
        self.skip()
        return self.text.startswith(token, self.pos)

    def fail(self, why: str):
        end = self.pos + 1 if self.pos > self.start else self.start + 12  # the word, up to where it failed
        raise ValueError(f"{self.where}: {self.orig[self.start:end].strip()!r}: {why}")

    def value(self) -> float:
        """A real value: a number, ``[expression]``, a unary operation, or a sign before either."""
        self.skip()
        if self.peek("#"):
            self.pos += 11  # quote the parameter
            self.fail(_PARAMETERS)
        if self.peek("["):
            self.pos += 1
            return self.expression()
        for sign, factor in (("+", 1.0), ("-", -1.0)):
            if self.peek(sign) and not _NUMBER.match(self.text, self.pos):
                self.pos += 1
                return factor * self.value()
        name = next((u for u in _UNARY if self.text.startswith(u, self.pos)), None)
        if name is not None:
            self.pos += len(name)
            return self.unary(name)
        m = _NUMBER.match(self.text, self.pos)
        if m is None:
            self.fail("not a number or an expression")
        self.pos = m.end()
        return float(m.group())

    def bracketed(self) -> float:
        if not self.peek("["):
            self.fail("a unary operation takes a bracketed value")
        self.pos += 1
        return self.expression()

    def unary(self, name: str) -> float:
        x = self.bracketed()
        if not math.isfinite(x):
            self.fail(f"{name}: its value overflows")
        if name == "ATAN":
            if not self.peek("/"):
                self.fail("ATAN takes two bracketed values: ATAN[y]/[x]")
            self.pos += 1
            return math.degrees(math.atan2(x, self.bracketed()))
        if (name in ("ACOS", "ASIN") and abs(x) > 1) or (name == "LN" and x <= 0) or (name == "SQRT" and x < 0):
            self.fail(f"{name}[{x:g}]: out of the operation's domain")
        if name == "ROUND":
            return float(math.floor(abs(x) + 0.5)) * (1.0 if x >= 0 else -1.0)
        table = {"ABS": abs, "ACOS": lambda v: math.degrees(math.acos(v)), "ASIN": lambda v: math.degrees(math.asin(v)),
                 "COS": lambda v: math.cos(math.radians(v)), "EXP": math.exp, "FIX": math.floor, "FUP": math.ceil,
                 "LN": math.log, "SIN": lambda v: math.sin(math.radians(v)), "SQRT": math.sqrt,
                 "TAN": lambda v: math.tan(math.radians(v))}
        try:
            return float(table[name](x))
        except OverflowError:
            self.fail(f"{name}[{x:g}]: overflows")

    def expression(self) -> float:
        """The rest of a bracketed expression, up to and including its ``]``."""
        self.depth += 1
        if self.depth > MAX_DEPTH:
            self.fail(f"expressions nested deeper than {MAX_DEPTH}")
        values, ops = [self.value()], []
        while True:
            self.skip()
            if self.peek("]"):
                self.pos += 1
                break
            op = next((o for o in _OPERATORS if self.text.startswith(o[0], self.pos)), None)
            if op is None:
                self.fail("an expression needs an operator (** * / MOD + - EQ NE GT GE LT LE AND OR XOR) or ']'")
            self.pos += len(op[0])
            while ops and ops[-1][1] >= op[1]:
                self._apply(values, ops.pop()[0])
            ops.append(op)
            values.append(self.value())
        while ops:
            self._apply(values, ops.pop()[0])
        self.depth -= 1
        return values[0]

    def _apply(self, values: list, op: str) -> None:
        b, a = values.pop(), values.pop()
        try:
            if op in ("/", "MOD") and b == 0:
                raise ZeroDivisionError
            if op == "**" and a < 0 and b != int(b):
                self.fail(f"[{a:g} ** {b:g}]: a negative number to a non-integer power")
            r = {"**": lambda: a ** b, "*": lambda: a * b, "/": lambda: a / b, "MOD": lambda: math.fmod(a, b) +
                 (abs(b) if math.fmod(a, b) < 0 else 0.0), "+": lambda: a + b, "-": lambda: a - b,
                 "EQ": lambda: a == b, "NE": lambda: a != b, "GT": lambda: a > b, "GE": lambda: a >= b,
                 "LT": lambda: a < b, "LE": lambda: a <= b, "AND": lambda: a != 0 and b != 0,
                 "OR": lambda: a != 0 or b != 0, "XOR": lambda: (a != 0) != (b != 0)}[op]()
        except ZeroDivisionError:
            self.fail(f"[{a:g} {op} {b:g}]: division by zero")
        except OverflowError:
            self.fail(f"[{a:g} {op} {b:g}]: overflows")
        if not math.isfinite(r):
            self.fail(f"[{a:g} {op} {b:g}]: overflows")
        values.append(float(r))


def words(text: str, where: str) -> list[tuple[str, float, str]]:
    """[(LETTER, value, text)] of a comment-free line (the letter ``@`` or ``^`` for LinuxCNC's
    polar words); anything else is refused."""
    body = text.strip()
    r = _Reader(body, where)
    out = []
    while True:
        r.skip()
        if r.pos >= len(body):
            return out
        start, letter = r.pos, body[r.pos].upper()
        r.start = start  # a refusal quotes the word from its letter
        if not (letter.isalpha() or letter in "@^"):
            r.fail(_PARAMETERS if letter == "#" else
                   "not a G-code word (a letter and a number)")
        r.pos += 1
        r.skip()
        if r.pos >= len(body) or not (r.text[r.pos] in "0123456789.+-[#" or r.text.startswith(_UNARY, r.pos)):
            r.pos = start
            r.fail("not a G-code word (a letter and a number)")
        value = r.value()
        if not math.isfinite(value) or abs(value) > MAX_WORD:
            raise ValueError(f"{where}: {body[start:r.pos].strip()}: out of range (|value| > {MAX_WORD:g})")
        out.append((letter, value, letter + "".join(body[start + 1:r.pos].split())))
