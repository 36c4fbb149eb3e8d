"""The FLTL parser: formulas and fluent declarations in MTSA/LTSA syntax (paper, Sect. "FLTL").

Formulas use ``[]`` (always), ``<>`` (eventually), ``X`` (next), ``U`` (until), ``W`` (weak
until), ``!``, ``&&``, ``||``, ``->``, ``<->``, parentheses and the constants ``true`` and
``false``. Atoms are fluent names and action labels, dotted (``at.1.2``) or bracketed
(``go[1][2]``, read as ``go.1.2``). Precedence, loosest first: ``<->``, ``->`` (right
associative), ``||``, ``&&``, ``U`` and ``W`` (right associative), then the unary operators.
``X``, ``U`` and ``W`` are operators only as whole words: ``X1``, ``Xpos`` and ``U.2`` are names.

Fluents are declared as ``Name = <{a, b}, {c}, initial>`` or, as in MTSA,
``fluent Name = <{a, b}, {c}> initially 0``; a set of one action may drop its braces.

The grammar lives in ``fltl.lark`` and is parsed with lark's LALR(1) parser, which takes time
linear in the length of the text; the parse tree is turned into the AST of
:mod:`assured.planning.logic.formula` without recursion, so deeply nested input cannot overflow the
stack. Every input either parses or raises :class:`~assured.errors.FormulaSyntaxError` with the
line, the column, a caret excerpt and what was expected, in plain words. lark is imported and
the parser built on the first formula or fluent read: a mission of patterns never pays for it.
"""

from __future__ import annotations

import dataclasses
import functools
import re
from collections.abc import Sequence
from typing import TYPE_CHECKING

from assured import config
from assured.errors import FormulaSyntaxError, InputError, SourceLocation, caret_excerpt
from assured.planning.automata.labels import normalise_label
from assured.planning.logic.formula import (
    Always,
    And,
    Atom,
    Const,
    Eventually,
    Fluent,
    Formula,
    Iff,
    Implies,
    Next,
    Not,
    Or,
    Until,
    WeakUntil,
    depth,
)

if TYPE_CHECKING:
    from lark import Lark, Token, Tree
    from lark.exceptions import UnexpectedToken

__all__ = ["parse_fluent", "parse_formula", "reserved_word", "reserved_words"]


@functools.cache
def reserved_words() -> dict[str, str]:
    """The words a formula reads as operators or constants (so they cannot name a fluent, an
    action or a region), each with the grammar's name of its token; taken from the formula
    grammar itself: its literal terminals that the label pattern would also match.

    >>> sorted(reserved_words())
    ['U', 'W', 'X', 'false', 'true']
    """
    terminals = _parser("formula").terminals
    label = next(t for t in terminals if t.name == "LABEL").pattern.to_regexp()
    return {t.pattern.value: t.name for t in terminals
            if t.pattern.type == "str" and re.fullmatch(label, t.pattern.value)}


def reserved_word(name: str) -> str | None:
    """Why ``name`` cannot name a fluent or region (it is a word of the formula language), or
    None when it can."""
    token = reserved_words().get(name)
    if token is None:
        return None
    kind = "constant" if token in ("TRUE", "FALSE") else "operator"
    return (f"'{name}' is a word of the formula language (the {token.lower().replace('_', ' ')} "
            f"{kind}), so a formula could never refer to it")

_BINARY: dict[str, type[And | Or | Implies | Iff | Until | WeakUntil]] = {
    "iff": Iff, "implies": Implies, "or_": Or, "and_": And, "until": Until,
    "weak_until": WeakUntil,
}
_UNARY: dict[str, type[Not | Next | Always | Eventually]] = {
    "not_": Not, "next": Next, "always": Always, "eventually": Eventually,
}
_BINARY_TOKENS = frozenset({"IFF", "IMPLIES", "OR", "AND", "UNTIL", "WEAK_UNTIL"})
_UNARY_TOKENS = frozenset({"NOT", "NEXT", "ALWAYS", "EVENTUALLY"})
_OPERAND_TOKENS = frozenset({"LABEL", "TRUE", "FALSE"})
# Tokens after which a formula is complete, and tokens that can begin one.
_ENDS_FORMULA = _OPERAND_TOKENS | {"RPAR"}
_STARTS_FORMULA = _OPERAND_TOKENS | _UNARY_TOKENS | {"LPAR"}
_BINARY_LIST = "'&&', '||', '->', '<->', 'U' or 'W'"

# Near misses of operators, and what to write instead.
_CHARACTER_HINTS = {
    "&": "'&' alone is not an operator: write '&&' for 'and'",
    "|": "'|' alone is not an operator: write '||' for 'or'",
    "-": "'-' alone is not an operator: write '->' for 'implies'",
    "=": "'=' is not an operator: write '<->' for 'if and only if'",
    "<": "'<' alone is not an operator: write '<>' for 'eventually' or '<->' for 'iff'",
    ">": "'>' alone is not an operator: write '->' for 'implies'",
    "~": "negation is written '!'",
    "[": "'[' starts either '[]' (always) or an index such as go[1][2]; ranges such as "
         "[0..2] are not allowed in a formula",
    "]": "']' without a matching '[': write '[]' for 'always' or an index such as go[1][2]",
    ".": "a label part is missing around '.': labels look like at.1.2 (parts of letters, "
         "digits and '_')",
    "{": "sets of actions belong in fluent declarations, not in formulas",
}
_WORD_HINTS = {
    "u": "the until operator is written 'U'",
    "w": "the weak until operator is written 'W'",
    "x": "the next operator is written 'X'",
    "and": "write '&&' for 'and'",
    "or": "write '||' for 'or'",
    "not": "write '!' for 'not'",
    "implies": "write '->' for 'implies'",
    "iff": "write '<->' for 'iff'",
    "G": "write '[]' for 'always'",
    "F": "write '<>' for 'eventually'",
}


@functools.cache
def _parser(start: str) -> Lark:
    # lark (and its grammar of grammars, built when it is imported) is loaded on the first
    # formula: a mission of patterns only never pays for it
    from importlib import resources

    from lark import Lark

    source = resources.files("assured.planning.logic").joinpath("fltl.lark")
    grammar = source.read_text(encoding="utf-8")
    return Lark(grammar, start=start, parser="lalr", lexer="basic")


@dataclasses.dataclass(frozen=True)
class _Text:
    """The text being parsed and where it sits in its file (for locations and excerpts)."""

    text: str
    source: str
    line_offset: int
    column_offset: int
    what: str  # "formula" or "fluent declaration"

    def location(self, line: int, column: int) -> SourceLocation:
        shift = self.column_offset if line == 1 else 0
        return SourceLocation(self.source, line + self.line_offset, column + shift)

    def at(self, token: Token) -> SourceLocation:
        return self.location(_line(token), _column(token))

    def error(self, message: str, line: int, column: int) -> FormulaSyntaxError:
        return FormulaSyntaxError(
            message, self.location(line, column), caret_excerpt(self.text, line, column)
        )

    def error_at(self, message: str, token: Token) -> FormulaSyntaxError:
        return self.error(message, _line(token), _column(token))

    def end(self) -> tuple[int, int]:
        """Line and column just past the last character that is not white space."""
        body = self.text.rstrip()
        lines = body.split("\n")
        return len(lines), len(lines[-1]) + 1


def _line_column(where: _Text, token: Token) -> str:
    location = where.at(token)
    return f"{location.line}:{location.column}"


def _line(token: Token) -> int:
    return token.line if token.line is not None else 1


def _column(token: Token) -> int:
    return token.column if token.column is not None else 1


def _after(token: Token) -> tuple[int, int]:
    """Line and column just past ``token``."""
    line = token.end_line if token.end_line is not None else _line(token)
    column = token.end_column if token.end_column is not None else _column(token) + len(token)
    return line, column


def _describe(token: Token | None, what: str) -> str:
    if token is None or token.type == "$END":
        return f"the end of the {what}"
    return f"'{token.value}'"


def parse_formula(
    text: str, source: str = "<formula>", line_offset: int = 0, column_offset: int = 0
) -> Formula:
    """Parse an FLTL formula; every node gets the :class:`SourceLocation` where its text starts.

    ``source`` names the text in locations (a file name, or a label such as ``<formula>``).
    A caller that found the formula at line ``L``, column ``C`` of a file passes
    ``line_offset=L - 1`` and ``column_offset=C - 1``: locations then point into the file
    (the column offset applies to the formula's first line only).

    Raises :class:`FormulaSyntaxError` for any text that is not a formula; no other exception
    escapes. Time is linear in the length of ``text`` (LALR(1) parsing).
    """
    where = _Text(text, source, line_offset, column_offset, "formula")
    if not text.strip():
        raise where.error(
            "empty formula: write an FLTL formula such as '[] !at.0.2' or '[]<> at.1.2'", 1, 1
        )
    from lark.exceptions import LarkError, UnexpectedToken

    tokens = _tokens(where, "formula")
    try:
        tree = _parser("formula").parse(text)
    except UnexpectedToken as exc:
        raise _formula_token_error(where, tokens, exc) from None
    except LarkError as exc:  # any other parser failure still becomes a syntax error
        raise where.error(f"cannot read the formula ({exc})", 1, 1) from None
    formula = _to_formula(where, tree)
    nesting = depth(formula)
    if nesting > config.MAX_FORMULA_DEPTH:
        raise where.error(
            f"the formula nests its operators {nesting} deep, more than the limit of "
            f"{config.MAX_FORMULA_DEPTH}: split it into several formulas, or name a long "
            "choice of actions with a fluent (F = <{a, b, ...}, {...}>)", 1, 1,
        )
    return formula


def _tokens(where: _Text, start: str) -> list[Token]:
    from lark.exceptions import LarkError, UnexpectedCharacters

    try:
        return list(_parser(start).lex(where.text))
    except UnexpectedCharacters as exc:
        position = exc.pos_in_stream if exc.pos_in_stream is not None else len(where.text)
        char = where.text[position] if position < len(where.text) else ""
        hint = _CHARACTER_HINTS.get(char, "")
        if char.isdigit():
            hint = "a name cannot start with a digit (names look like at.1.2 or AtBot)"
        message = f"unexpected character {char!r} in the {where.what}"
        if hint:
            message += f": {hint}"
        raise where.error(message, exc.line, exc.column) from None
    except LarkError as exc:
        raise where.error(f"cannot read the {where.what} ({exc})", 1, 1) from None


def _token_index(tokens: Sequence[Token], bad: Token) -> int:
    if bad.type == "$END":
        return len(tokens)
    for index, token in enumerate(tokens):
        if token.start_pos == bad.start_pos:
            return index
    return len(tokens)


def _open_parentheses(tokens: Sequence[Token], opening: str, closing: str) -> list[Token]:
    stack: list[Token] = []
    for token in tokens:
        if token.type == opening:
            stack.append(token)
        elif token.type == closing and stack:
            stack.pop()
    return stack


def _formula_token_error(
    where: _Text, tokens: Sequence[Token], exc: UnexpectedToken
) -> FormulaSyntaxError:
    """Say in plain words what went wrong at the first token the parser could not accept."""
    index = _token_index(tokens, exc.token)
    bad = tokens[index] if index < len(tokens) else None
    previous = tokens[index - 1] if index > 0 else None
    opened = _open_parentheses(tokens[:index], "LPAR", "RPAR")
    prev_kind = previous.type if previous is not None else None
    prev_text = _describe(previous, "formula")
    after_operator = prev_kind in _BINARY_TOKENS | _UNARY_TOKENS or prev_kind == "LPAR"

    if bad is None:
        line, column = _after(previous) if previous is not None else where.end()
        if after_operator:
            message = f"expected a formula after {prev_text}, found the end of the formula"
        elif opened:
            opening = _line_column(where, opened[-1])
            message = f"unclosed '(' opened at {opening}: add a matching ')'"
        else:
            message = f"unexpected end of the formula after {prev_text}"
        return where.error(message, line, column)

    bad_text = _describe(bad, "formula")
    if after_operator and prev_kind != "LPAR":
        message = f"expected a formula after {prev_text}, found {bad_text}"
    elif bad.type == "RPAR" and not opened:
        message = "unexpected ')': no '(' is open here; remove it or add the missing '('"
    elif bad.type == "RPAR" and prev_kind == "LPAR":
        message = "expected a formula inside '()'"
    elif bad.type in _BINARY_TOKENS:
        where_text = "between '(' and" if prev_kind == "LPAR" else "before"
        message = f"expected a formula {where_text} {bad_text}"
    elif bad.type in _STARTS_FORMULA and prev_kind in _ENDS_FORMULA:
        message = (f"missing operator between {prev_text} and {bad_text}: "
                   f"expected {_BINARY_LIST}")
        # a word the user may have meant as an operator: 'a u b', 'a and b', 'G a', 'x a'
        candidates = [t for t in (bad, previous) if t is not None and t.type == "LABEL"]
        hints = [_WORD_HINTS.get(str(t.value)) or _WORD_HINTS.get(str(t.value).lower())
                 for t in candidates]
        hint = next((h for h in hints if h), None)
        if hint:
            message += f" ({hint})"
    else:
        expected = ", ".join(sorted(str(e) for e in exc.expected))
        message = f"unexpected {bad_text} after {prev_text} (the parser expected {expected})"
    return where.error_at(message, bad)


def _label(where: _Text, token: Token) -> str:
    try:
        return normalise_label(str(token.value))
    except InputError as exc:  # the grammar only lets valid labels through; kept as a guard
        raise where.error_at(str(exc), token) from None


def _to_formula(where: _Text, tree: Tree[Token] | Token) -> Formula:
    """Bottom-up conversion of the lark tree (iterative: lark lists subtrees children first)."""
    from lark import Token

    if isinstance(tree, Token):  # pragma: no cover - the grammar always wraps tokens in a rule
        raise where.error_at(f"unexpected {_describe(tree, 'formula')}", tree)
    done: dict[int, Formula] = {}

    def child(node: Tree[Token] | Token) -> Formula:
        if isinstance(node, Token):  # pragma: no cover - operands are always subtrees
            raise where.error_at(f"unexpected {_describe(node, 'formula')}", node)
        return done[id(node)]

    for node in tree.iter_subtrees():
        rule = str(node.data)
        kids = node.children
        result: Formula
        if rule == "atom":
            token = _first_token(kids)
            result = Atom(_label(where, token), where=where.at(token))
        elif rule in ("true", "false"):
            result = Const(rule == "true", where=where.at(_first_token(kids)))
        elif rule == "group":
            inner = child(kids[1])
            result = dataclasses.replace(inner, where=where.at(_first_token(kids)))
        elif rule in _UNARY:
            operand = child(kids[1])
            result = _UNARY[rule](operand, where=where.at(_first_token(kids)))
        elif rule in _BINARY:
            left, right = child(kids[0]), child(kids[2])
            result = _BINARY[rule](left, right, where=left.where)
        else:  # pragma: no cover - every rule of the grammar is handled above
            raise where.error(f"internal parser error: unknown rule {rule!r}", 1, 1)
        done[id(node)] = result
    return done[id(tree)]


def _first_token(children: Sequence[Tree[Token] | Token]) -> Token:
    from lark import Token

    for item in children:
        if isinstance(item, Token):
            return item
    raise AssertionError("a grammar rule without tokens")  # pragma: no cover


# ---- fluent declarations ------------------------------------------------------------------------

_FLUENT_EXPECTED = {
    "FLUENT_KEYWORD": "'fluent'",
    "EQUALS": "'='",
    "LANGLE": "'<'",
    "RANGLE": "'>'",
    "LBRACE": "'{'",
    "RBRACE": "'}'",
    "COMMA": "','",
    "INITIALLY": "'initially'",
}


def parse_fluent(
    text: str, source: str = "<fluent>", line_offset: int = 0, column_offset: int = 0
) -> Fluent:
    """Parse ``Name = <{a, b}, {c}, initial>`` or ``fluent Name = <{a, b}, {c}> initially 0``.

    The initial value is ``true``, ``false``, ``0`` or ``1`` (``false`` when omitted); a set of
    one action may drop its braces (``<alert.on, alert.off>``); labels are normalised
    (``go[1][2]`` -> ``go.1.2``). Locations and offsets work as in :func:`parse_formula`.
    Raises :class:`FormulaSyntaxError` for anything else.
    """
    where = _Text(text, source, line_offset, column_offset, "fluent declaration")
    if not text.strip():
        raise where.error(
            "empty fluent declaration: write one such as 'Alert = <alert.on, alert.off, false>'",
            1, 1,
        )
    from lark.exceptions import LarkError, UnexpectedToken

    tokens = _tokens(where, "fluent")
    try:
        tree = _parser("fluent").parse(text)
    except UnexpectedToken as exc:
        raise _fluent_token_error(where, tokens, exc) from None
    except LarkError as exc:
        raise where.error(f"cannot read the fluent declaration ({exc})", 1, 1) from None
    return _to_fluent(where, tree)


def _fluent_token_error(
    where: _Text, tokens: Sequence[Token], exc: UnexpectedToken
) -> FormulaSyntaxError:
    index = _token_index(tokens, exc.token)
    bad = tokens[index] if index < len(tokens) else None
    previous = tokens[index - 1] if index > 0 else None
    expected = {str(e) for e in exc.expected}
    words: list[str] = []
    if previous is None or previous.type == "FLUENT_KEYWORD":
        words.append("the fluent's name")
        expected.discard("LABEL")
    if expected & {"NUMBER", "TRUE", "FALSE"}:
        words.append("an initial value (true, false, 0 or 1)")
        expected -= {"NUMBER", "TRUE", "FALSE", "LABEL"}
    if "LABEL" in expected:
        words.append("an action label")
    words += sorted(_FLUENT_EXPECTED[e] for e in expected if e in _FLUENT_EXPECTED)
    if "$END" in expected:
        words.append("the end of the declaration")
    wanted = " or ".join(words) if words else "something else"
    found = _describe(bad, "fluent declaration")
    message = f"expected {wanted}"
    if previous is not None:
        message += f" after {_describe(previous, 'fluent declaration')}"
    message += f", found {found}"
    if bad is None:
        for opening, closing, name in (("LBRACE", "RBRACE", "{"), ("LANGLE", "RANGLE", "<")):
            unclosed = _open_parentheses(tokens, opening, closing)
            if unclosed:
                opened_at = _line_column(where, unclosed[-1])
                message += f" ('{name}' opened at {opened_at} is not closed)"
                break
        line, column = _after(previous) if previous is not None else where.end()
        return where.error(message, line, column)
    if bad.type in _UNARY_TOKENS | _BINARY_TOKENS | {"TRUE", "FALSE"} and str(bad.value) in (
        reserved_words().keys() | {"[]", "<>"}
    ) and "LABEL" in {str(e) for e in exc.expected}:
        message += f" ({bad.value!r} is a formula operator or constant, not a name)"
    return where.error_at(message, bad)


_INITIAL_VALUES = {"true": True, "false": False, "0": False, "1": True}


def _initial(where: _Text, token: Token) -> bool:
    value = _INITIAL_VALUES.get(str(token.value).lower())
    if value is None:
        raise where.error_at(
            f"{str(token.value)!r} is not an initial value: write true, false, 0 or 1", token
        )
    return value


def _to_fluent(where: _Text, tree: Tree[Token]) -> Fluent:
    from lark import Token, Tree

    children = tree.children
    tokens = [c for c in children if isinstance(c, Token)]
    name_token = next(t for t in tokens if t.type == "LABEL")
    name = _label(where, name_token)
    reason = reserved_word(name)
    if reason is not None:
        raise where.error_at(f"{name!r} cannot name a fluent: {reason}", name_token)
    sets = [c for c in children
            if isinstance(c, Tree) and c.data in ("braced_set", "single_action")]
    initiating, terminating = (
        frozenset(_label(where, t) for t in s.children
                  if isinstance(t, Token) and t.type == "LABEL")
        for s in sets
    )
    initial = False
    given: Token | None = None
    for part in children:
        if isinstance(part, Tree) and part.data in ("initial_part", "initially"):
            keyword, value = (t for t in part.children if isinstance(t, Token))
            if given is not None:
                first = _line_column(where, given)
                raise where.error_at(
                    f"the initial value of {name} is given twice (also at {first}): "
                    "keep either '<..., initial>' or 'initially ...'", keyword,
                )
            initial = _initial(where, value)
            given = value
    if not initiating and not terminating:
        angle = next(t for t in tokens if t.type == "LANGLE")
        raise where.error_at(
            f"fluent {name} has no actions: list the actions that make it true, then those "
            "that make it false, e.g. <{at.1.0}, {go.0.0}>", angle,
        )
    return Fluent(name, initiating, terminating, initial, where=where.at(tokens[0]))
