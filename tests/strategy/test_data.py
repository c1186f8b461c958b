import csv

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from tabletennis.errors import DataFormatError
from tabletennis.strategy import data as rd


def sample(n_rallies=3, strokes=2) -> rd.RallyData:
    rows = []
    for r in range(n_rallies):
        for k in range(strokes):
            rows.append({"player": "Naive 1", "condition": "competitive", "game": 0, "rally": r,
                         "stroke": k, "server": "player" if r % 2 == 0 else "opponent",
                         "ball_x": 0.1 * k, "ball_y": -0.8, "ball_speed": 5.5, "alpha_py": 0.1,
                         "alpha_pz": 0.3, "player_x": 0.2, "player_y": -0.1, "opponent_x": -0.1,
                         "opponent_y": -3.5, "opponent_vx": 0.4, "opponent_vy": 0.0,
                         "target_x": -0.3, "target_y": -2.6 - 0.01 * r, "speed": 8.25,
                         "alpha_oy": -0.2, "alpha_oz": 0.25,
                         "outcome": ("win" if r % 2 else "loss") if k == strokes - 1 else ""})
    return rd.RallyData({c: np.array([row[c] for row in rows],
                                     dtype=object if s.kind == "str" else None)
                         for c, s in zip(rd.COLUMNS, rd.SCHEMA)})


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_round_trip(tmp_path, suffix):
    d = sample()
    path = tmp_path / f"rallies{suffix}"
    rd.write(d, path)
    back = rd.read(path)
    assert back.equals(d)
    np.testing.assert_array_equal(back.outcome_sign(), [0, -1, 0, 1, 0, -1])
    assert list(np.unique(back.rally_keys())) == [0, 1, 2]


def write_rows(path, header, rows):
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)


def csv_rows(tmp_path):
    path = tmp_path / "good.csv"
    rd.write_csv(sample(), path)
    with path.open() as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


@pytest.mark.parametrize("row,field,value,message", [
    (2, "ball_speed", "fast", "row 2: field 'ball_speed': 'fast' is not a number"),
    (1, "alpha_oz", "nan", "row 1: field 'alpha_oz'"),
    (3, "speed", "-1.0", "row 3: field 'speed'"),
    (4, "outcome", "draw", "row 4: field 'outcome': 'draw'"),
    (5, "condition", "friendly", "row 5: field 'condition'"),
    (2, "rally", "-1", "row 2: field 'rally'"),
    (6, "game", "1.5", "row 6: field 'game': '1.5' is not an integer"),
    (1, "player", "", "row 1: field 'player'"),
])
def test_csv_bad_value_names_file_row_and_field(tmp_path, row, field, value, message):
    header, rows = csv_rows(tmp_path)
    rows[row - 1][header.index(field)] = value
    path = tmp_path / "bad.csv"
    write_rows(path, header, rows)
    with pytest.raises(DataFormatError) as e:
        rd.read(path)
    assert str(path) in str(e.value) and message in str(e.value)


def test_csv_structure_errors(tmp_path):
    header, rows = csv_rows(tmp_path)
    path = tmp_path / "bad.csv"
    write_rows(path, header[:-1] + ["result"], rows)
    with pytest.raises(DataFormatError, match="missing \\['outcome'\\], unknown \\['result'\\]"):
        rd.read(path)
    write_rows(path, header, [rows[0][:-1]])
    with pytest.raises(DataFormatError, match="row 1: 22 fields, expected 23"):
        rd.read(path)
    # stroke 1 of rally 0 before its stroke 0
    write_rows(path, header, [rows[1], rows[0]])
    with pytest.raises(DataFormatError, match="row 1: field 'stroke': 1"):
        rd.read(path)
    # an outcome on a stroke the rally continues after
    bad = [list(r) for r in rows[:2]]
    bad[0][header.index("outcome")] = "win"
    write_rows(path, header, bad)
    with pytest.raises(DataFormatError, match="row 1: field 'outcome'.*row 2 continues"):
        rd.read(path)
    with pytest.raises(DataFormatError, match="unknown rally file type"):
        rd.read(tmp_path / "x.pkl")


def test_parquet_schema_is_checked(tmp_path):
    d = sample()
    good = tmp_path / "good.parquet"
    rd.write_parquet(d, good)
    table = pq.read_table(good)
    # a float column stored as strings
    i = table.schema.get_field_index("speed")
    bad = table.set_column(i, "speed", pa.array([str(v) for v in d["speed"]]))
    path = tmp_path / "bad.parquet"
    pq.write_table(bad, path)
    with pytest.raises(DataFormatError, match="field 'speed': column type string, expected double"):
        rd.read(path)
    # a null
    vals = d["target_x"].tolist()
    vals[3] = None
    bad = table.set_column(table.schema.get_field_index("target_x"), "target_x",
                           pa.array(vals, type=pa.float64()))
    pq.write_table(bad, path)
    with pytest.raises(DataFormatError, match="row 4: field 'target_x': missing value"):
        rd.read(path)
    # an out-of-range value
    vals = d["alpha_pz"].tolist()
    vals[2] = 3.0
    bad = table.set_column(table.schema.get_field_index("alpha_pz"), "alpha_pz",
                           pa.array(vals, type=pa.float64()))
    pq.write_table(bad, path)
    with pytest.raises(DataFormatError, match=f"{path}: row 3: field 'alpha_pz': 3.0"):
        rd.read(path)
    pq.write_table(table.drop(["outcome"]), path)
    with pytest.raises(DataFormatError, match="missing \\['outcome'\\]"):
        rd.read(path)
    path.write_bytes(b"not parquet at all")
    with pytest.raises(DataFormatError, match="not a readable Parquet file"):
        rd.read(path)
