"""The rally data model (thesis section 4.2.3) and its files: one row per stroke of the subject.

A row holds the stroke's state s = [d_b, |v_b|, alpha_py, alpha_pz, d_s, d_o, v_o, g] and action
a = [p_b, |v_b|, alpha_oy, alpha_oz], plus which rally it belongs to and, on the subject's last stroke
of a rally, the terminal state that followed (win / loss). Positions are (x, y) in the world frame W
of tabletennis.frames with the subject at the near (robot) end; the opponent's court is the far half.

Columns (SCHEMA: name, kind, meaning):
  player (str), condition (cooperative | nice | competitive: thesis 4.3.1's conditions 1-3),
  game, rally, stroke (int >= 0; strokes of a rally numbered 0, 1, ... in file order),
  server (player | opponent: the rally state g),
  ball_x, ball_y [m]: where the opponent's ball bounced on the subject's court (a serve: the hit point),
  ball_speed [m/s] >= 0, alpha_py, alpha_pz [rad]: its speed and bouncing angles there (serve: 0),
  player_x, player_y, opponent_x, opponent_y [m]: racket hands when the stroke is chosen,
  opponent_vx, opponent_vy [m/s]: the opponent's hand velocity then,
  target_x, target_y [m]: where the subject's ball first met the table (or the net / floor if it
  missed), speed [m/s] >= 0, alpha_oy, alpha_oz [rad]: its speed and bouncing angles there,
  outcome ("" | win | loss): set only on a rally's last stroke, if the rally was decided.

Files: CSV (a header row with exactly these columns) or Parquet (pyarrow; these columns with string /
int64 / double types). Reading checks every value and raises DataFormatError naming the file, the row
(1-based, header not counted) and the field; nothing in a file is evaluated (no pickles).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tabletennis.errors import DataFormatError

CONDITIONS = ("cooperative", "nice", "competitive")
SERVERS = ("player", "opponent")
OUTCOMES = ("", "win", "loss")


@dataclass(frozen=True)
class Column:
    name: str
    kind: str                       # "str", "int", "float"
    choices: tuple[str, ...] | None = None
    lo: float = -math.inf
    hi: float = math.inf


_F = lambda n, lo=-10.0, hi=10.0: Column(n, "float", None, lo, hi)   # noqa: E731
SCHEMA: tuple[Column, ...] = (
    Column("player", "str"), Column("condition", "str", CONDITIONS),
    Column("game", "int", None, 0), Column("rally", "int", None, 0), Column("stroke", "int", None, 0),
    Column("server", "str", SERVERS),
    _F("ball_x"), _F("ball_y"), _F("ball_speed", 0.0, 60.0),
    _F("alpha_py", -math.pi, math.pi), _F("alpha_pz", -math.pi / 2, math.pi / 2),
    _F("player_x"), _F("player_y"), _F("opponent_x"), _F("opponent_y"),
    _F("opponent_vx", -20.0, 20.0), _F("opponent_vy", -20.0, 20.0),
    _F("target_x"), _F("target_y"), _F("speed", 0.0, 60.0),
    _F("alpha_oy", -math.pi, math.pi), _F("alpha_oz", -math.pi / 2, math.pi / 2),
    Column("outcome", "str", OUTCOMES),
)
COLUMNS = tuple(c.name for c in SCHEMA)
_BY_NAME = {c.name: c for c in SCHEMA}
_DTYPES = {"str": object, "int": np.int64, "float": np.float64}


class RallyData:
    """Columns of stroke rows: `columns[name]` is an (N,) numpy array (object for strings)."""

    def __init__(self, columns: dict[str, np.ndarray], *, source: str = "<memory>"):
        missing = [c for c in COLUMNS if c not in columns]
        extra = sorted(set(columns) - set(COLUMNS))
        if missing or extra:
            raise DataFormatError(f"{source}: missing column(s) {missing}, unknown column(s) {extra}; "
                                  f"expected {list(COLUMNS)}")
        n = {len(columns[c]) for c in COLUMNS}
        if len(n) > 1:
            raise DataFormatError(f"{source}: columns have different lengths {sorted(n)}")
        self.columns = {c.name: np.asarray(columns[c.name], dtype=_DTYPES[c.kind])
                        for c in SCHEMA}
        validate(self.columns, source)

    def __len__(self) -> int:
        return len(self.columns["player"])

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def select(self, mask: np.ndarray) -> "RallyData":
        mask = np.asarray(mask)
        return RallyData({k: v[mask] for k, v in self.columns.items()})

    @staticmethod
    def concatenate(parts: list["RallyData"]) -> "RallyData":
        if not parts:
            return RallyData.empty()
        return RallyData({c: np.concatenate([p.columns[c] for p in parts]) for c in COLUMNS})

    @staticmethod
    def empty() -> "RallyData":
        return RallyData({c.name: np.zeros(0, dtype=_DTYPES[c.kind]) for c in SCHEMA})

    def rally_keys(self) -> np.ndarray:
        """(N,) an integer id per row, equal for the rows of one rally (player, condition, game,
        rally), numbered in order of first appearance."""
        keys = list(zip(self["player"], self["condition"], self["game"].tolist(),
                        self["rally"].tolist()))
        ids: dict[tuple, int] = {}
        return np.array([ids.setdefault(k, len(ids)) for k in keys], dtype=np.int64)

    def outcome_sign(self) -> np.ndarray:
        """(N,) +1 win, -1 loss, 0 not terminal."""
        o = self["outcome"]
        return (o == "win").astype(float) - (o == "loss").astype(float)

    def equals(self, other: "RallyData") -> bool:
        return all(np.array_equal(self[c], other[c]) for c in COLUMNS)


def validate(columns: dict[str, np.ndarray], source: str) -> None:
    """Raises DataFormatError at the first bad value: file, row (1-based), field, value."""
    n = len(columns["player"])
    for c in SCHEMA:
        a = columns[c.name]
        if c.kind == "float":
            bad = ~np.isfinite(a) | (a < c.lo) | (a > c.hi)
            if bad.any():
                r = int(np.argmax(bad))
                raise DataFormatError(f"{source}: row {r + 1}: field {c.name!r}: {float(a[r])!r} is "
                                      f"not a finite number in [{c.lo:.4g}, {c.hi:.4g}]")
        elif c.kind == "int":
            bad = a < c.lo
            if bad.any():
                r = int(np.argmax(bad))
                raise DataFormatError(f"{source}: row {r + 1}: field {c.name!r}: {int(a[r])} is "
                                      f"negative")
        else:
            for r in range(n):
                v = a[r]
                if not isinstance(v, str) or (c.choices is None and not v) or (
                        c.choices is not None and v not in c.choices):
                    want = f"one of {list(c.choices)}" if c.choices else "a non-empty string"
                    raise DataFormatError(f"{source}: row {r + 1}: field {c.name!r}: {v!r} is not "
                                          f"{want}")
    # Rally structure: strokes 0, 1, ... in order; an outcome only on a rally's last stroke.
    last: dict[tuple, tuple[int, int]] = {}
    for r in range(n):
        key = (columns["player"][r], columns["condition"][r], int(columns["game"][r]),
               int(columns["rally"][r]))
        stroke = int(columns["stroke"][r])
        prev = last.get(key)
        want = 0 if prev is None else prev[0] + 1
        if stroke != want:
            raise DataFormatError(f"{source}: row {r + 1}: field 'stroke': {stroke} follows stroke "
                                  f"{None if prev is None else prev[0]} of the same rally; expected "
                                  f"{want}")
        if prev is not None and columns["outcome"][prev[1]]:
            raise DataFormatError(f"{source}: row {prev[1] + 1}: field 'outcome': "
                                  f"{columns['outcome'][prev[1]]!r} on a stroke that is not the "
                                  f"rally's last (row {r + 1} continues it)")
        last[key] = (stroke, r)


# CSV ----------------------------------------------------------------------------------------------

def write_csv(data: RallyData, path: str | Path) -> None:
    path = Path(path)
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        cols = [data[c].tolist() for c in COLUMNS]
        for row in zip(*cols):
            w.writerow([repr(v) if isinstance(v, float) else v for v in row])


def read_csv(path: str | Path) -> RallyData:
    path = Path(path)
    src = str(path)
    if not path.is_file():
        raise DataFormatError(f"{src}: no such file")
    with path.open(newline="") as f:
        reader = csv.reader(f)
        header = next(reader, None)
        if header is None:
            raise DataFormatError(f"{src}: empty file (expected a header row {list(COLUMNS)})")
        if tuple(header) != COLUMNS:
            missing = [c for c in COLUMNS if c not in header]
            extra = [c for c in header if c not in COLUMNS]
            raise DataFormatError(f"{src}: header {header} does not match the schema: missing "
                                  f"{missing}, unknown {extra}; expected {list(COLUMNS)} in order")
        values: dict[str, list] = {c: [] for c in COLUMNS}
        for r, row in enumerate(reader, start=1):
            if len(row) != len(COLUMNS):
                raise DataFormatError(f"{src}: row {r}: {len(row)} fields, expected {len(COLUMNS)}")
            for c, text in zip(SCHEMA, row):
                values[c.name].append(_parse(text, c, src, r))
    return RallyData({c.name: np.array(values[c.name], dtype=_DTYPES[c.kind]) for c in SCHEMA},
                     source=src)


def _parse(text: str, c: Column, src: str, r: int):
    if c.kind == "str":
        return text
    try:
        if c.kind == "int":
            return int(text)
        return float(text)
    except ValueError:
        raise DataFormatError(f"{src}: row {r}: field {c.name!r}: {text!r} is not "
                              f"{'an integer' if c.kind == 'int' else 'a number'}") from None


# Parquet ------------------------------------------------------------------------------------------

def _arrow_schema():
    import pyarrow as pa
    kinds = {"str": pa.string(), "int": pa.int64(), "float": pa.float64()}
    return pa.schema([(c.name, kinds[c.kind]) for c in SCHEMA])


def write_parquet(data: RallyData, path: str | Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq
    schema = _arrow_schema()
    arrays = [pa.array(data[c.name].tolist(), type=schema.field(c.name).type) for c in SCHEMA]
    pq.write_table(pa.Table.from_arrays(arrays, schema=schema), str(path))


def read_parquet(path: str | Path) -> RallyData:
    import pyarrow.parquet as pq
    path = Path(path)
    src = str(path)
    if not path.is_file():
        raise DataFormatError(f"{src}: no such file")
    try:
        table = pq.read_table(str(path))
    except Exception as e:   # pyarrow raises its own ArrowInvalid / OSError kinds
        raise DataFormatError(f"{src}: not a readable Parquet file: {e}") from e
    want = _arrow_schema()
    names = table.schema.names
    missing = [c for c in COLUMNS if c not in names]
    extra = [c for c in names if c not in COLUMNS]
    if missing or extra:
        raise DataFormatError(f"{src}: columns do not match the schema: missing {missing}, unknown "
                              f"{extra}")
    columns = {}
    for c in SCHEMA:
        col = table.column(c.name)
        if not col.type.equals(want.field(c.name).type):
            raise DataFormatError(f"{src}: field {c.name!r}: column type {col.type}, expected "
                                  f"{want.field(c.name).type}")
        values = col.to_pylist()
        for r, v in enumerate(values, start=1):
            if v is None:
                raise DataFormatError(f"{src}: row {r}: field {c.name!r}: missing value (null)")
        columns[c.name] = np.array(values, dtype=_DTYPES[c.kind])
    return RallyData(columns, source=src)


def read(path: str | Path) -> RallyData:
    """Reads a .csv or .parquet rally file (by suffix)."""
    suffix = Path(path).suffix.lower()
    if suffix == ".csv":
        return read_csv(path)
    if suffix in (".parquet", ".pq"):
        return read_parquet(path)
    raise DataFormatError(f"{path}: unknown rally file type {suffix!r}; expected .csv or .parquet")


def write(data: RallyData, path: str | Path) -> None:
    suffix = Path(path).suffix.lower()
    if suffix == ".csv":
        return write_csv(data, path)
    if suffix in (".parquet", ".pq"):
        return write_parquet(data, path)
    raise DataFormatError(f"{path}: unknown rally file type {suffix!r}; expected .csv or .parquet")
