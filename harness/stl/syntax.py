"""Signal Temporal Logic formulas as text: tokens, a recursive-descent parser, the tree.

The language is RTAMT's discrete-time STL, the part a requirement on a run needs::

    formula  := implies
    implies  := or ( ('implies' | '->') implies )?          right-associative
    or       := and ( ('or' | '||' | '|') and )*
    and      := until ( ('and' | '&&' | '&') until )*
    until    := unary ( 'until' interval? unary )?
    unary    := ('not' | '!') unary | ('always' | 'eventually') interval? unary
              | '(' formula ')' | expr cmp expr               cmp: < <= > >= == !=
    interval := '[' expr (',' | ':') expr ']'                  seconds, constants only
    expr     := term (('+' | '-') term)* ;  term := factor (('*' | '/') factor)*
    factor   := number | name | '-' factor | 'abs' '(' expr ')' | '(' expr ')'

A name is a signal or a constant (``target_radius``, ``validation.max_path_deviation``,
``robots[1].speed``): which is which, the caller says (``Names``). A temporal operator
without an interval ranges over the rest of the run; inside another temporal operator it
needs one (its value near the end would depend on where the run was cut off). Every
problem is a ``FormulaError`` with the 0-based character position it was found at.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

__all__ = ["Formula", "FormulaError", "NameKind", "Names", "Node", "parse"]

KEYWORDS = {"always", "eventually", "until", "not", "and", "or", "implies", "abs"}
# what a name means to the caller: a signal (a value per instant), a constant, or unknown
NameKind = Literal["signal", "constant"] | None
Names = Callable[[str], NameKind]


class FormulaError(ValueError):
    """A formula that cannot be used: ``message``, found at character ``position`` (0-based)."""

    def __init__(self, message: str, position: int):
        self.message, self.position = message, position
        super().__init__(f"{message} (at character {position})")


@dataclass(frozen=True)
class Node:
    """A node of the tree: ``op`` (a number "num", a "name", an arithmetic or comparison
    operator, "neg", "abs", "not", "and", "or", "implies", "always", "eventually",
    "until"), its ``args`` (child nodes), ``value`` (a number's value, a name's text),
    ``interval`` (lo, hi) constant nodes of a temporal operator, None when unbounded,
    ``pos`` where its text starts."""

    op: str
    args: tuple[Node, ...] = ()
    value: float | str | None = None
    interval: tuple[Node, Node] | None = None
    pos: int = 0

    @property
    def boolean(self) -> bool:
        """Whether the node is a formula (true or false at an instant) rather than a number."""
        return self.op in BOOLEAN

    def names(self) -> set[str]:
        """Every name under this node, intervals included."""
        own = {str(self.value)} if self.op == "name" else set()
        bounds = self.interval or ()
        return own.union(*(a.names() for a in (*self.args, *bounds)))


TEMPORAL = ("always", "eventually", "until")
COMPARISONS = ("<", "<=", ">", ">=", "==", "!=")
BOOLEAN = {*COMPARISONS, "not", "and", "or", "implies", *TEMPORAL}


@dataclass(frozen=True)
class Formula:
    """A parsed formula: its ``text`` and the ``root`` of its tree."""

    text: str
    root: Node

    def names(self) -> set[str]:
        """Every signal and constant the formula reads."""
        return self.root.names()


_TOKEN = re.compile(r"""
    (?P<space>\s+)
  | (?P<number>(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)
  | (?P<name>[A-Za-z_]\w*)
  | (?P<op><=|>=|==|!=|->|&&|\|\||[<>!&|()\[\],:+\-*/])
""", re.VERBOSE)
_SUFFIX = re.compile(r"(?:\.[A-Za-z_]\w*|\[\d+\])+")  # .field and [index] of a key path


MAX_LENGTH, MAX_DEPTH = 2000, 40  # characters; nesting of parentheses


def tokens(text: str) -> list[tuple[str, str, int]]:
    """(kind, text, position) of every token, ending with ("end", "", len(text))."""
    if len(text) > MAX_LENGTH:
        raise FormulaError(f"expected a formula of at most {MAX_LENGTH} characters, found {len(text)}", MAX_LENGTH)
    out, pos, depth = [], 0, 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None:
            raise FormulaError(f"unexpected character {text[pos]!r}", pos)
        kind, word = m.lastgroup or "", m.group()
        if kind == "name" and word not in KEYWORDS:
            suffix = _SUFFIX.match(text, m.end())
            if suffix is not None:
                word += suffix.group()
        if kind != "space":
            out.append(("keyword" if word in KEYWORDS else kind, word, pos))
        depth += word in ("(", "[")
        depth -= word in (")", "]")
        if depth > MAX_DEPTH:
            raise FormulaError(f"expected at most {MAX_DEPTH} nested parentheses", pos)
        pos += len(word)
    out.append(("end", "", len(text)))
    return out


class _Parser:
    def __init__(self, text: str, names: Names):
        self.text, self.names = text, names
        self.toks = tokens(text)
        self.k = 0
        self.memo: dict[int, tuple[Node, int] | FormulaError] = {}

    # -- tokens
    def peek(self) -> tuple[str, str, int]:
        return self.toks[self.k]

    def take(self, *words: str) -> tuple[str, str, int] | None:
        tok = self.toks[self.k]
        if tok[1] in words and tok[0] in ("op", "keyword"):
            self.k += 1
            return tok
        return None

    def expect(self, word: str, what: str) -> None:
        if self.take(word) is None:
            _, found, pos = self.peek()
            raise FormulaError(f"expected {what}, found {_found(found)}", pos)

    # -- formulas
    def formula(self) -> Node:
        left = self.disjunction()
        tok = self.take("implies", "->")
        if tok is None:
            return left
        return Node("implies", (left, self.formula()), pos=left.pos)

    def disjunction(self) -> Node:
        return self._chain(self.conjunction, "or", ("or", "||", "|"))

    def conjunction(self) -> Node:
        return self._chain(self.until, "and", ("and", "&&", "&"))

    def _chain(self, operand, op: str, words: tuple[str, ...]) -> Node:
        node = operand()
        while self.take(*words) is not None:
            node = Node(op, (node, operand()), pos=node.pos)
        return node

    def until(self) -> Node:
        left = self.unary()
        tok = self.take("until")
        if tok is None:
            return left
        interval = self.interval()
        return Node("until", (left, self.unary()), interval=interval, pos=tok[2])

    def unary(self) -> Node:
        tok = self.take("not", "!")
        if tok is not None:
            return Node("not", (self.unary(),), pos=tok[2])
        tok = self.take("always", "eventually")
        if tok is not None:
            interval = self.interval()
            return Node(tok[1], (self.unary(),), interval=interval, pos=tok[2])
        return self.atom()

    def atom(self) -> Node:
        start = self.k
        tried: FormulaError | None = None
        if self.peek()[1] == "(":
            # "(" opens a formula or an arithmetic expression: try the formula first, once
            # per position (remembered, so that nested parentheses cost no more than once)
            if start not in self.memo:
                self.k += 1
                try:
                    inner = self.formula()
                    self.expect(")", "')'")
                    self.memo[start] = (inner, self.k)
                except FormulaError as err:
                    self.memo[start] = err
            done = self.memo[start]
            if not isinstance(done, FormulaError):
                self.k = done[1]
                return done[0]
            tried, self.k = done, start
        try:
            left = self.expr()
        except FormulaError as err:  # neither reading worked: report the one that got further
            raise err if tried is None or err.position >= tried.position else tried from None
        _, word, pos = self.peek()
        tok = self.take(*COMPARISONS)
        if tok is None:
            raise FormulaError(f"expected a comparison (<, <=, >, >=, ==, !=) after the expression, found "
                               f"{_found(word)}: a number is not a formula", pos)
        return Node(tok[1], (left, self.expr()), pos=left.pos)

    def interval(self) -> tuple[Node, Node] | None:
        if self.take("[") is None:
            return None
        lo = self.expr(constant=True)
        if self.take(",", ":") is None:
            _, found, pos = self.peek()
            raise FormulaError(f"expected ',' between the interval's bounds, found {_found(found)}", pos)
        hi = self.expr(constant=True)
        self.expect("]", "']' closing the interval")
        return lo, hi

    # -- arithmetic
    def expr(self, constant: bool = False) -> Node:
        node = self.term(constant)
        while (tok := self.take("+", "-")) is not None:
            node = Node(tok[1], (node, self.term(constant)), pos=node.pos)
        return node

    def term(self, constant: bool) -> Node:
        node = self.factor(constant)
        while (tok := self.take("*", "/")) is not None:
            node = Node(tok[1], (node, self.factor(constant)), pos=node.pos)
        return node

    def factor(self, constant: bool) -> Node:
        kind, word, pos = self.peek()
        if self.take("-") is not None:
            return Node("neg", (self.factor(constant),), pos=pos)
        if self.take("abs") is not None:
            self.expect("(", "'(' after abs")
            inner = self.expr(constant)
            self.expect(")", "')'")
            return Node("abs", (inner,), pos=pos)
        if self.take("(") is not None:
            inner = self.expr(constant)
            self.expect(")", "')'")
            return inner
        if kind == "number":
            self.k += 1
            return Node("num", value=float(word), pos=pos)
        if kind == "name":
            self.k += 1
            meaning = self.names(word)
            if meaning is None:
                raise FormulaError(f"unknown name {word!r}", pos)
            if constant and meaning == "signal":
                raise FormulaError(f"an interval's bounds are constants (seconds), found the signal {word!r}", pos)
            return Node("name", value=word, pos=pos)
        raise FormulaError(f"expected a number, a signal or a constant, found {_found(word)}", pos)


def _found(word: str) -> str:
    return f"{word!r}" if word else "the end of the formula"


def parse(text: str, names: Names) -> Formula:
    """Parse ``text``; ``names(name)`` says whether a name is a "signal", a "constant" or
    unknown (None). Raises ``FormulaError`` (with its position) on a syntax error, an
    unknown name, a number where a formula belongs, or an unbounded temporal operator
    inside another one."""
    if not isinstance(text, str) or not text.strip():
        raise FormulaError("expected a formula, found an empty text", 0)
    parser = _Parser(text, names)
    try:
        root = parser.formula()
    except RecursionError:  # hundreds of prefix operators in a row
        raise FormulaError("expected a formula nested less deeply", parser.peek()[2]) from None
    _, word, pos = parser.peek()
    if word:
        raise FormulaError(f"expected the end of the formula or an operator, found {word!r}", pos)
    if not root.boolean:
        raise FormulaError("a number is not a formula: compare it, e.g. clearance >= 0", 0)
    _check_nesting(root, None)
    return Formula(text, root)


def _check_nesting(node: Node, outer: Node | None) -> None:
    """An unbounded temporal operator inside another temporal operator is refused."""
    if node.op in TEMPORAL:
        if node.interval is None and outer is not None:
            raise FormulaError(f"'{node.op}' inside '{outer.op}' needs an interval, e.g. {node.op}[0, 5]",
                               node.pos)
        outer = node
    for child in node.args:
        if child.boolean:
            _check_nesting(child, outer)
