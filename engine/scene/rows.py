"""``Rows``: a kind of component's data as arrays, one row per component, and the fields that read them.

As Bevy's or Unity's entities keep each component's data in tables, a component whose class declares
:class:`RowField` attributes keeps them in a :class:`Rows` store: its own one-row store while it stands alone, a
system's shared store while a system steps it with all the others of its kind. The component reads and writes
``self.velocity`` as ever; the system reads ``rows.velocity`` (N, 3) for all of them at once, with no copy.
"""

from __future__ import annotations

import numpy as np

Spec = dict[str, tuple[tuple[int, ...], type]]


class Rows:
    """Arrays of ``fields`` (name to (row shape, dtype)), grown by doubling; ``holders[k]`` is row ``k``'s
    component."""

    def __init__(self, fields: Spec, capacity: int = 1):
        self.fields = fields
        self.count = 0
        self.holders: list = []
        self._arrays = {name: np.zeros((max(capacity, 1), *shape), kind) for name, (shape, kind) in fields.items()}

    def __len__(self) -> int:
        return self.count

    def __getattr__(self, name: str) -> np.ndarray:
        """``rows.velocity``: the used rows of that field, a view."""
        arrays = self.__dict__.get("_arrays")
        if arrays is None or name not in arrays:
            raise AttributeError(name)
        return arrays[name][:self.count]

    def array(self, name: str) -> np.ndarray:
        """Every allocated row of field ``name`` (a component's row indexes it)."""
        return self._arrays[name]

    def append(self, holder) -> int:
        """A new row (zeros) for ``holder``; its index."""
        if self.count == len(next(iter(self._arrays.values()))):
            for name, old in self._arrays.items():
                grown = np.zeros((2 * len(old), *old.shape[1:]), old.dtype)
                grown[:len(old)] = old
                self._arrays[name] = grown
        self.holders.append(holder)
        self.count += 1
        return self.count - 1

    def copy_row(self, source: Rows, row: int, into: int) -> None:
        """Row ``row`` of ``source`` into row ``into``, for the fields both have."""
        for name, array in self._arrays.items():
            if name in source._arrays:
                array[into] = source._arrays[name][row]


class RowField:
    """A component's attribute kept in its rows: a float or bool for a scalar field, a writable view for a vector."""

    def __init__(self, shape: tuple[int, ...] = (), kind: type = np.float64):
        self.shape, self.kind = shape, kind

    def __set_name__(self, owner, name: str) -> None:
        self.name = name

    def __get__(self, obj, owner=None):
        if obj is None:
            return self
        value = obj._rows._arrays[self.name][obj._row]
        if self.shape:
            return value
        return bool(value) if self.kind is np.bool_ else float(value)

    def __set__(self, obj, value) -> None:
        obj._rows._arrays[self.name][obj._row] = value


class OptionalVector:
    """A vector field that may be None: the vector in field ``name``, and whether it is set in ``name + "_set"``."""

    def __set_name__(self, owner, name: str) -> None:
        self.name, self.flag = name, name + "_set"

    def __get__(self, obj, owner=None):
        if obj is None:
            return self
        if not obj._rows._arrays[self.flag][obj._row]:
            return None
        return obj._rows._arrays[self.name][obj._row]

    def __set__(self, obj, value) -> None:
        obj._rows._arrays[self.flag][obj._row] = value is not None
        if value is not None:
            obj._rows._arrays[self.name][obj._row] = value


def row_spec(cls) -> Spec:
    """The fields every :class:`RowField` and :class:`OptionalVector` of ``cls`` (and its bases) keeps."""
    spec: Spec = {}
    for klass in reversed(cls.__mro__):
        for name, field in vars(klass).items():
            if isinstance(field, RowField):
                spec[name] = (field.shape, field.kind)
            elif isinstance(field, OptionalVector):
                spec[name] = ((3,), np.float64)
                spec[name + "_set"] = ((), np.bool_)
    return spec


class RowComponent:
    """A mixin: the component's :class:`RowField` attributes live in a one-row store of its own until a system
    :meth:`moves <move_to>` them into the system's store."""

    _rows: Rows
    _row: int

    def _own_rows(self) -> None:
        self._rows = Rows(row_spec(type(self)))
        self._row = self._rows.append(self)

    def move_to(self, rows: Rows) -> int:
        """Keep this component's fields in ``rows`` (a new row there, its values copied); the row."""
        row = rows.append(self)
        rows.copy_row(self._rows, self._row, row)
        self._rows, self._row = rows, row
        return row

    def move_home(self) -> None:
        """Back into a one-row store of its own, keeping its values (the system let it go)."""
        source, row = self._rows, self._row
        self._own_rows()
        self._rows.copy_row(source, row, 0)


def rows_for(members: list, before: list, spec: Spec) -> Rows:
    """A system's store for ``members`` (components with :class:`RowComponent`): the components of ``before`` that
    are not members any more go back to stores of their own, and each member's fields move in."""
    for old in before:
        if not any(old is m for m in members):
            old.move_home()
    rows = Rows(spec, capacity=len(members))
    for component in members:
        component.move_to(rows)
    return rows
