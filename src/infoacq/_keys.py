"""The one declaration of a configurable parameter: :class:`Key`.

Every configurable component declares its parameters with a :class:`Key`: a planner its
options (:class:`~infoacq.planning.options.PlannerSpec`), a model the constructor fields that
are scenario keys (:func:`~infoacq.models._config.config_key`), the scenario schema every key
of a scenario file (:func:`~infoacq.sim.config.schema.key`). A key states its kind, meaning,
range, choices, lengths and former names once; the same declaration checks a value:

* :meth:`Key.check`: a keyword argument of a library call (a planner option), one-line
  :class:`~infoacq.errors.ModelError` ``"rvi option tol: must be >= 0; got -1 (...)"``;
* :meth:`Key.convert`: a value read from a scenario file (scalars and arrays of numbers),
  one-line :class:`~infoacq.errors.ConfigError` ``"sensor.r0: must be finite and > 0; ..."``;
* :meth:`Key.check_field`: a number given to a model's constructor, one-line
  :class:`~infoacq.errors.ModelError` ``"sensor.r0 must be finite and > 0; got 0.0 (...)"``.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

from ._validate import close_match, interval_text, outside_interval
from .errors import ConfigError, ModelError

__all__ = ["KINDS", "Choices", "Key", "entries", "fmt", "type_name"]

#: Value kinds a key may declare (see :class:`Key`).
KINDS = (
    "float",
    "int",
    "bool",
    "str",
    "strs",
    "floats",
    "ints",
    "matrix",
    "table",
    "tables",
    "named_tables",
    "options",
    "one_of",
    "callable",
)

#: The allowed strings of a ``"str"`` key, or a function returning them (a registry's names).
Choices = tuple[str, ...] | Callable[[], Sequence[str]]


# --------------------------------------------------------------------------------------------
# Message pieces
# --------------------------------------------------------------------------------------------


def type_name(value: Any) -> str:
    """The TOML type of ``value`` in words (``"an integer"``, ``"a table"``, ...)."""
    names = {bool: "a boolean", int: "an integer", float: "a number", str: "a string"}
    if isinstance(value, Mapping):
        return "a table"
    if isinstance(value, list | tuple):
        return "an array"
    return names.get(type(value), type(value).__name__)


def fmt(value: Any) -> str:
    """``repr(value)``, shortened to one readable piece of a message."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def entries(n: int, word: str = "entry", plural: str = "entries") -> str:
    """``n`` with ``word`` in agreement: ``"1 entry"``, ``"4 entries"``."""
    return f"{n} {word if n == 1 else plural}"


# --------------------------------------------------------------------------------------------
# The declaration
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Key:
    """What one configurable parameter accepts: a planner option, a model field that is a
    scenario key, or a key of the scenario schema.

    Attributes:
        kind: one of :data:`KINDS`. ``"floats"``/``"ints"``/``"strs"``: arrays of
            numbers/integers/strings;
            ``"matrix"``: an array of rows of numbers; ``"table"``: a nested section (the
            field's dataclass); ``"tables"``: an array of such tables; ``"named_tables"``: a
            table of tables by name (``[filters.imm]``), the names the ``choices``, each
            table parsed by the dataclass ``section.section(name)``; ``"options"``: a
            table of scalars checked by the section's validator; ``"one_of"``: one of the
            ``forms``, chosen by the TOML type of the value; ``"callable"``: a function
            (planner options for library use only, never in a scenario file).
        doc: what the parameter means (one line; goes into the generated key list).
        name: the parameter's name where the key does not sit on a dataclass field that
            names it (a planner option: its keyword).
        low, high: the allowed range (numbers and the entries of arrays of numbers).
        low_open, high_open: whether ``low`` / ``high`` are excluded.
        allow_inf: a ``"float"`` key that also takes ``inf`` (and ``-inf`` where the range
            allows it and the key is not a planner option; never NaN).
        nullable: whether ``None`` is allowed (e.g. "no budget"); a scenario file cannot
            write ``None`` (TOML has no null), it leaves the key out for the default.
        hint: what the number is, quoted when it is out of range.
        choices: the allowed strings, or a function returning them (a registry's names).
        length: the exact number of entries (arrays) or of columns (matrices).
        min_len: the least number of entries (arrays) or of rows (matrices).
        rows: the exact number of rows (matrices).
        forms: ``(TOML type, Key)`` alternatives of a ``"one_of"`` key; TOML types are
            ``"number"``, ``"string"``, ``"array"``, ``"table"``.
        expect: what a ``"one_of"`` key must be, in words (for the error message).
        section: the dataclass of a ``"table"``/``"tables"`` key (or a form of it); of a
            ``"named_tables"`` key, a class whose ``section(name)`` gives each name's.
        required: whether a file must give the key (even if the dataclass has a default).
        missing: the fix quoted when a required key is missing.
        aliases: former names, still accepted with a :class:`DeprecationWarning`.
        omit_default: leave the key out of written files when it has its default (for
            keys added later, so that written files stay as they were).
        conflicts: keys of the same table that cannot be given together with this one.
        moved_from: former keys of the same table that are now entries of this
            ``"named_tables"`` key under the same name (``filters`` with ``("imm",)``: a
            table ``[imm]`` is read as ``[filters.imm]``, with a :class:`DeprecationWarning`;
            giving both is an error).
    """

    kind: str
    doc: str
    name: str = ""
    low: float | None = None
    low_open: bool = False
    high: float | None = None
    high_open: bool = False
    allow_inf: bool = False
    nullable: bool = False
    hint: str = ""
    choices: Choices = ()
    length: int | None = None
    min_len: int = 0
    rows: int | None = None
    forms: tuple[tuple[str, Key], ...] = ()
    expect: str = ""
    section: type[Any] | None = None
    required: bool = False
    missing: str = "add it"
    aliases: tuple[str, ...] = ()
    omit_default: bool = False
    conflicts: tuple[str, ...] = ()
    moved_from: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"Key.kind must be one of {KINDS}; got {self.kind!r}")

    @property
    def configurable(self) -> bool:
        """Whether a scenario file may set the parameter (callables may not)."""
        return self.kind != "callable"

    def choice_names(self) -> tuple[str, ...]:
        """The allowed strings (a registry's current names if ``choices`` is a function)."""
        return tuple(self.choices() if callable(self.choices) else self.choices)

    def range_text(self) -> str:
        """The allowed range in words, e.g. ``">= 0"`` or ``"> 0 and < 1"``."""
        return interval_text(self.low, self.low_open, self.high, self.high_open)

    def _outside(self, x: float) -> bool:
        return outside_interval(x, self.low, self.low_open, self.high, self.high_open)

    def _finite_enough(self, x: float) -> bool:
        """Finite, or infinite where ``allow_inf`` (the sign is the range's to decide)."""
        return math.isfinite(x) or (self.allow_inf and math.isinf(x))

    # ----------------------------------------------------------------- library calls

    def check(self, value: Any, where: str) -> Any:
        """``value`` if it is valid for this key as a keyword argument, else a one-line
        :class:`~infoacq.errors.ModelError` (the check of a planner option).

        Args:
            value: the value given.
            where: how to name the parameter in the message (e.g. ``"rvi option tol"``).
        """
        if value is None:
            if self.nullable:
                return None
            raise ModelError(f"{where}: must be {self._type_word()}; got None")
        if self.kind == "callable":
            if not callable(value):
                raise ModelError(f"{where}: must be callable; got {type(value).__name__}")
            return value
        if self.kind == "bool":
            if not isinstance(value, bool):
                raise ModelError(f"{where}: must be a boolean (true or false); got {value!r}")
            return value
        if self.kind not in ("float", "int"):
            return self.convert(where, value, error=ModelError)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ModelError(f"{where}: must be {self._type_word()}; got {value!r}")
        if self.kind == "int":
            if not isinstance(value, int):
                raise ModelError(f"{where}: must be an integer; got {value!r}")
            out: float = int(value)
        else:
            out = float(value)
            if math.isnan(out) or (math.isinf(out) and not (self.allow_inf and out > 0)):
                raise ModelError(f"{where}: must be a finite number; got {value!r}")
        if self._outside(out):
            raise ModelError(f"{where}: must be {self.range_text()}; got {value!r} ({self.doc})")
        return out

    def _type_word(self) -> str:
        word = {"float": "a number", "int": "an integer", "bool": "a boolean"}.get(
            self.kind, "a callable"
        )
        return f"{word} or None" if self.nullable else word

    # ----------------------------------------------------------------- model fields

    def check_field(self, name: str, value: Any) -> Any:
        """A number given to a model constructor, checked against the declared range
        (``"float"``: anything ``float()`` takes; ``"int"``: an integer); other kinds are
        returned unchanged (their shapes are the model's to check).

        Raises:
            ModelError: ``"name must be finite and > 0; got 0.0 (hint)"``.
        """
        if self.kind not in ("float", "int"):
            return value
        extra = f" ({self.hint})" if self.hint else ""
        if self.kind == "int":
            try:
                if isinstance(value, bool):
                    raise TypeError
                n = operator.index(value)
            except TypeError:
                raise ModelError(f"{name} must be an integer; got {value!r}") from None
            if self._outside(n):
                raise ModelError(f"{name} must be {self.range_text()}; got {value!r}{extra}")
            return n
        try:
            x = float(value)
        except (TypeError, ValueError):
            raise ModelError(f"{name} must be a number; got {value!r}") from None
        if not self._finite_enough(x) or self._outside(x):
            raise ModelError(f"{name} must be {self._number_words()}; got {value!r}{extra}")
        return x

    # ----------------------------------------------------------------- scenario values

    def _number_words(self) -> str:
        interval = self.range_text()
        if self.allow_inf:
            return interval + " (inf allowed)" if interval else "a number (inf allowed)"
        return "finite and " + interval if interval else "a finite number"

    def convert(self, path: str, value: Any, error: type[ModelError] = ConfigError) -> Any:
        """``value`` of the key at ``path`` of a scenario validated and converted (floats,
        tuples), for the value kinds ``"float"``, ``"int"``, ``"bool"``, ``"str"``,
        ``"floats"``, ``"ints"``, ``"strs"`` and ``"matrix"``; the section kinds are the schema's.

        Raises:
            ConfigError: one line starting with ``path`` (or ``error``).
            TypeError: for a section kind (``"table"``, ``"tables"``, ``"named_tables"``,
                ``"options"``, ``"one_of"``) or ``"callable"``.
        """
        kind = self.kind
        if kind == "float":
            return self._number(path, value, error)
        if kind == "int":
            return self._integer(path, value, error)
        if kind == "bool":
            if not isinstance(value, bool):
                raise error(f"{path}: must be a boolean (true or false); got {fmt(value)}")
            return value
        if kind == "str":
            return self._string(path, value, error)
        if kind == "floats":
            item = replace(self, kind="float", length=None, min_len=0)
            items = self._array(path, value, "numbers", error)
            return tuple(item._number(f"{path}[{i}]", v, error) for i, v in enumerate(items))
        if kind == "ints":
            item = replace(self, kind="int", length=None, min_len=0)
            items = self._array(path, value, "integers", error)
            return tuple(item._integer(f"{path}[{i}]", v, error) for i, v in enumerate(items))
        if kind == "strs":
            item = replace(self, kind="str", length=None, min_len=0)
            items = self._array(path, value, "strings", error)
            return tuple(item._string(f"{path}[{i}]", v, error) for i, v in enumerate(items))
        if kind == "matrix":
            return self._matrix(path, value, error)
        raise TypeError(f"{path}: a {kind!r} key is not a value the key itself converts")

    def _number(self, path: str, value: Any, error: type[ModelError]) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise error(f"{path}: must be a number; got {type_name(value)} {fmt(value)}")
        x = float(value)
        if not self._finite_enough(x) or self._outside(x):
            extra = f" ({self.hint})" if self.hint else ""
            raise error(f"{path}: must be {self._number_words()}; got {fmt(value)}{extra}")
        return x

    def _integer(self, path: str, value: Any, error: type[ModelError]) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise error(f"{path}: must be an integer; got {type_name(value)} {fmt(value)}")
        if self.low is not None and value < self.low:
            raise error(f"{path}: must be >= {self.low:g}; got {value}")
        if self.high is not None and value > self.high:
            raise error(f"{path}: must be <= {self.high:g}; got {value}")
        return int(value)

    def _string(self, path: str, value: Any, error: type[ModelError]) -> str:
        if not isinstance(value, str):
            raise error(f"{path}: must be a string; got {type_name(value)}")
        choices = self.choice_names()
        if choices and value not in choices:
            close = close_match(value, choices)
            hint = f" (did you mean {close!r}?)" if close else ""
            raise error(
                f"{path}: must be one of {', '.join(map(repr, choices))}; got {value!r}{hint}"
            )
        return value

    def _array(self, path: str, value: Any, what: str, error: type[ModelError]) -> list[Any]:
        if not isinstance(value, list | tuple):
            raise error(f"{path}: must be an array of {what}; got {type_name(value)}")
        if self.length is not None and len(value) != self.length:
            raise error(f"{path}: must have {entries(self.length)}; got {len(value)}")
        if len(value) < self.min_len:
            raise error(f"{path}: must have at least {entries(self.min_len)}; got {len(value)}")
        return list(value)

    def _matrix(
        self, path: str, value: Any, error: type[ModelError]
    ) -> tuple[tuple[float, ...], ...]:
        cols = f" of {self.length} numbers" if self.length is not None else " of numbers"
        if self.rows is not None:
            if not isinstance(value, list | tuple) or len(value) != self.rows:
                got = f"{len(value)} rows" if isinstance(value, list | tuple) else type_name(value)
                raise error(f"{path}: must be a {self.rows}x{self.length} matrix; got {got}")
        elif not isinstance(value, list | tuple) or len(value) < self.min_len:
            need = "a non-empty array" if self.min_len else "an array"
            raise error(f"{path}: must be {need} of rows{cols}; got {type_name(value)}")
        row = Key("floats", self.doc, length=self.length)
        return tuple(row.convert(f"{path}[{i}]", r, error) for i, r in enumerate(value))
