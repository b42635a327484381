"""State without code: trees of JSON values and NumPy arrays, and a reader that validates them.

An optimiser's or a run's state is a *tree*: dicts with string keys, lists, ``None``, bools, ints,
floats, strings and NumPy arrays of numbers. `pack` splits a tree into JSON-ready data and
named arrays; `unpack` joins them again. Nothing in a tree names a class or a function, so
reading one cannot run code (unlike a pickle).

`StateReader` reads a tree back field by field, checking each one's type, shape,
finiteness and range, and refuses a missing or unexpected field with a ``ValueError`` that names it
(``optimizer.w must have shape (20, 6), got (3,)``).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

_ARRAY = "__array__"
"""The key of a JSON object that stands for an array: ``{"__array__": "a0"}``."""

BIT_GENERATORS: dict[str, type[np.random.BitGenerator]] = {
    "PCG64": np.random.PCG64,
    "PCG64DXSM": np.random.PCG64DXSM,
    "MT19937": np.random.MT19937,
    "Philox": np.random.Philox,
    "SFC64": np.random.SFC64,
}
"""NumPy's bit generators by the name their ``state`` carries: the only ones a state may rebuild."""


def generator_state(rng: np.random.Generator) -> dict[str, Any]:
    """The state of a Generator as a tree (its bit generator's ``state``)."""
    return dict(rng.bit_generator.state)


def pack(tree: Any) -> tuple[Any, dict[str, NDArray[Any]]]:
    """(JSON-ready data, arrays by name): every array in ``tree`` replaced by a reference.

    ``TypeError`` for a value that is not part of a tree (a programming error, not bad input)."""
    arrays: dict[str, NDArray[Any]] = {}

    def walk(value: Any) -> Any:
        if isinstance(value, np.ndarray):
            if value.dtype.kind not in "biuf":
                raise TypeError(f"an array of dtype {value.dtype} cannot be saved without pickle")
            key = f"a{len(arrays)}"
            arrays[key] = value
            return {_ARRAY: key}
        if isinstance(value, np.generic):
            return value.item()
        if value is None or isinstance(value, bool | int | float | str):
            return value
        if isinstance(value, list | tuple):
            return [walk(item) for item in value]
        if isinstance(value, Mapping):
            if not all(isinstance(key, str) for key in value):
                raise TypeError("the keys of a state's dicts must be strings")
            if _ARRAY in value:
                raise TypeError(f"{_ARRAY!r} is reserved and cannot be a key of a state")
            return {key: walk(item) for key, item in value.items()}
        raise TypeError(f"a {type(value).__name__} cannot be part of a state")

    return walk(tree), arrays


def unpack(data: Any, arrays: Mapping[str, NDArray[Any]]) -> Any:
    """The tree that `pack` split into ``data`` and ``arrays``; ``ValueError`` for a reference
    to an array that is not there."""
    if isinstance(data, list):
        return [unpack(item, arrays) for item in data]
    if isinstance(data, dict):
        if set(data) == {_ARRAY}:
            key = data[_ARRAY]
            if not isinstance(key, str) or key not in arrays:
                raise ValueError(f"the state refers to an array {key!r} that is not in the file")
            return arrays[key]
        return {key: unpack(item, arrays) for key, item in data.items()}
    return data


class StateReader:
    """Reads the fields of one dict of a tree, validating each.

    Every field must be read once; `finish` then refuses any field nobody read, here and in
    every `child`.

    Parameters
    ----------
    tree
        the dict
    where
        its name in messages (``"optimizer"``, ``"checkpoint run.ckpt: optimizer"``)
    """

    def __init__(self, tree: Any, where: str) -> None:
        if not isinstance(tree, dict):
            raise ValueError(f"{where} must be a JSON object, got {_kind(tree)}")
        self.tree: dict[str, Any] = tree
        self.where = where
        self._read: set[str] = set()
        self._children: list[StateReader] = []

    def error(self, name: str, problem: str) -> ValueError:
        """A ``ValueError`` naming the field ``name``."""
        return ValueError(f"{self.where}.{name} {problem}")

    def value(self, name: str) -> Any:
        """The raw value of ``name`` (any JSON value or array); refused when missing."""
        if name not in self.tree:
            raise ValueError(f"{self.where} has no field {name!r}")
        self._read.add(name)
        return self.tree[name]

    def is_none(self, name: str) -> bool:
        """Whether ``name`` holds null (its value must then not be read again)."""
        return self.value(name) is None

    def child(self, name: str) -> StateReader:
        """A reader of the dict in ``name``."""
        reader = StateReader(self.value(name), f"{self.where}.{name}")
        self._children.append(reader)
        return reader

    def items(self, name: str, length: int | None = None) -> list[Any]:
        """The list in ``name`` (of ``length`` items, when given)."""
        value = self.value(name)
        if not isinstance(value, list):
            raise self.error(name, f"must be a list, got {_kind(value)}")
        if length is not None and len(value) != length:
            raise self.error(name, f"must have {length} items, got {len(value)}")
        return value

    def boolean(self, name: str) -> bool:
        value = self.value(name)
        if not isinstance(value, bool):
            raise self.error(name, f"must be true or false, got {_kind(value)}")
        return value

    def text(self, name: str, choices: Iterable[str] | None = None) -> str:
        value = self.value(name)
        if not isinstance(value, str):
            raise self.error(name, f"must be a string, got {_kind(value)}")
        if choices is not None and value not in (options := tuple(choices)):
            raise self.error(name, f"must be one of {', '.join(map(repr, options))}, got {value!r}")
        return value

    def integer(self, name: str, minimum: int | None = None, maximum: int | None = None) -> int:
        value = self.value(name)
        if not isinstance(value, int) or isinstance(value, bool):
            raise self.error(name, f"must be an integer, got {_kind(value)}")
        if (minimum is not None and value < minimum) or (maximum is not None and value > maximum):
            raise self.error(name, f"must be in {minimum}..{maximum}, got {value}")
        return value

    def number(self, name: str, positive: bool = False) -> float:
        """A finite float (an integer is accepted), > 0 when ``positive``."""
        value = self.value(name)
        if not isinstance(value, int | float) or isinstance(value, bool):
            raise self.error(name, f"must be a number, got {_kind(value)}")
        if not np.isfinite(value) or (positive and value <= 0):
            raise self.error(name, f"must be finite{' and > 0' if positive else ''}, got {value}")
        return float(value)

    def array(
        self,
        name: str,
        shape: tuple[int | None, ...],
        *,
        kind: str = "f",
        positive: bool = False,
        minimum: int | None = None,
        maximum: int | None = None,
    ) -> NDArray[Any]:
        """An array of ``shape`` (None: any length there), of dtype kind ``"f"`` (float64, finite,
        > 0 when ``positive``), ``"i"`` (integers within ``minimum``..``maximum``) or ``"b"``."""
        value = self.value(name)
        if not isinstance(value, np.ndarray):
            raise self.error(name, f"must be an array, got {_kind(value)}")
        expected = "(" + ", ".join("any" if n is None else str(n) for n in shape) + ")"
        if not _fits(value.shape, shape):
            raise self.error(name, f"must have shape {expected}, got {value.shape}")
        if kind == "f":
            if value.dtype != np.float64:
                raise self.error(name, f"must hold float64, got {value.dtype}")
            if not np.all(np.isfinite(value)):
                raise self.error(name, "holds non-finite values")
            if positive and not np.all(value > 0):
                raise self.error(name, "must be > 0 everywhere")
        elif kind == "i":
            if value.dtype.kind not in "iu":
                raise self.error(name, f"must hold integers, got {value.dtype}")
            below = minimum is not None and bool(np.any(value < minimum))
            if below or (maximum is not None and bool(np.any(value > maximum))):
                raise self.error(name, f"must hold integers in {minimum}..{maximum}")
        elif value.dtype != np.bool_:
            raise self.error(name, f"must hold booleans, got {value.dtype}")
        return value

    def generator(self, name: str) -> np.random.Generator:
        """A numpy Generator rebuilt from the bit generator state in ``name``."""
        state = self.value(name)
        kind = state.get("bit_generator") if isinstance(state, dict) else None
        if kind not in BIT_GENERATORS:
            raise self.error(name, f"must be the state of one of numpy's {', '.join(BIT_GENERATORS)}")
        bit_generator = BIT_GENERATORS[kind]()
        try:
            bit_generator.state = state
        except (TypeError, ValueError, KeyError, OverflowError) as error:
            raise self.error(name, f"is not a valid {kind} state ({error})") from None
        return np.random.Generator(bit_generator)

    def finish(self) -> None:
        """Refuse any field that was not read, here and in every child."""
        unread = sorted(set(self.tree) - self._read)
        if unread:
            raise ValueError(f"{self.where} has unexpected fields: {', '.join(unread)}")
        for child in self._children:
            child.finish()


def _fits(actual: tuple[int, ...], shape: tuple[int | None, ...]) -> bool:
    """Whether ``actual`` is ``shape``, where None matches any length."""
    return len(actual) == len(shape) and all(n is None or n == m for n, m in zip(shape, actual, strict=True))


def _kind(value: Any) -> str:
    return "an array" if isinstance(value, np.ndarray) else type(value).__name__
