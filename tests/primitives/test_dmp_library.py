"""Saving and loading learned primitives: round trip, and clear errors for wrong or damaged files."""

import zipfile

import numpy as np
import pytest

from tabletennis.errors import DataFormatError
from tabletennis.primitives.demos import striking_demonstration
from tabletennis.primitives.dmp import DmpConfig, Formulation, learn_primitive, rollout
from tabletennis.primitives.library import (
    FORMAT_NAME, LibraryEntry, load_library, load_primitive, save_library, save_primitive)


@pytest.fixture(scope="module")
def primitives():
    out = []
    for seed, f in ((0, Formulation.MUELLING), (1, Formulation.KOBER)):
        d = striking_demonstration(seed=seed)
        out.append(learn_primitive(d.t, d.position, d.velocity, d.acceleration, formulation=f,
                                   config=DmpConfig(n_basis=30)))
    return out


def arrays_of(path):
    with np.load(path, allow_pickle=False) as npz:
        return {k: npz[k] for k in npz.files}


def test_round_trip_keeps_every_number_and_the_behaviour(tmp_path, primitives):
    path = save_library(tmp_path / "lib.npz", [LibraryEntry(primitives[0], name="forehand 1",
                                                            augmented_state=np.arange(6.0)),
                                               primitives[1]])
    back = load_library(path)
    assert [e.name for e in back] == ["forehand 1", ""]
    np.testing.assert_array_equal(back[0].augmented_state, np.arange(6.0))
    assert back[1].augmented_state.shape == (0,)
    for original, entry in zip(primitives, back):
        p = entry.primitive
        assert p.formulation is original.formulation and p.config == original.config
        np.testing.assert_array_equal(p.weights, original.weights)
        assert p.duration == original.duration
        np.testing.assert_array_equal(rollout(p).position, rollout(original).position)
    assert not list(tmp_path.glob("*.partial"))


def test_single_primitive_helpers(tmp_path, primitives):
    path = save_primitive(tmp_path / "one.npz", primitives[0])
    np.testing.assert_array_equal(load_primitive(path).weights, primitives[0].weights)
    save_library(tmp_path / "two.npz", primitives)
    with pytest.raises(DataFormatError, match="holds 2 primitives"):
        load_primitive(tmp_path / "two.npz")


def test_missing_truncated_and_foreign_files_name_the_file(tmp_path, primitives):
    with pytest.raises(DataFormatError, match="no such primitive library file"):
        load_library(tmp_path / "nope.npz")
    path = save_library(tmp_path / "lib.npz", primitives)
    data = path.read_bytes()
    for cut in (len(data) // 2, len(data) - 10, 40):
        bad = tmp_path / f"cut{cut}.npz"
        bad.write_bytes(data[:cut])
        with pytest.raises(DataFormatError, match=f"cut{cut}.npz.*truncated"):
            load_library(bad)
    text = tmp_path / "notes.npz"
    text.write_text("hello")
    with pytest.raises(DataFormatError, match="notes.npz"):
        load_library(text)


def rewrite(tmp_path, source, **changes):
    arrays = arrays_of(source)
    for k, v in changes.items():
        key = k.replace("__", ".")
        if v is None:
            del arrays[key]
        else:
            arrays[key] = v
    out = tmp_path / "edited.npz"
    with open(out, "wb") as f:
        np.savez(f, **arrays)
    return out


@pytest.mark.parametrize("changes, message", [
    ({"format": np.array("something.else")}, "format is 'something.else'"),
    ({"version": np.array(2)}, "version 2 is not supported"),
    ({"count": np.array(3)}, "key 'p2.formulation' is missing"),
    ({"p0__weights": None}, "key 'p0.weights' is missing"),
    ({"p0__weights": np.zeros((7, 29))}, r"p0.weights must have shape \(D, 30\)"),
    ({"p1__goal_velocity": np.zeros(6)},
     r"'p1.goal_velocity' must be float with shape \(7,\), got dtype float64 shape \(6,\)"),
    ({"p0__duration": np.array(-1.0)}, "duration must be a positive"),
    ({"p0__start_position": np.full(7, np.nan)}, "p0.start_position' has non-finite"),
    ({"p0__formulation": np.array("spline")}, "p0.formulation is 'spline'"),
    ({"p0__config": np.array('{"n_basis": 1}')}, "p0.config is not a valid DmpConfig.*n_basis"),
    ({"version": np.array("1")}, "'version' must be an integer"),
])
def test_wrong_contents_name_the_key(tmp_path, primitives, changes, message):
    path = save_library(tmp_path / "lib.npz", primitives)
    with pytest.raises(DataFormatError, match=message):
        load_library(rewrite(tmp_path, path, **changes))


def test_the_format_is_self_describing(tmp_path, primitives):
    arrays = arrays_of(save_primitive(tmp_path / "p.npz", primitives[0]))
    assert str(arrays["format"]) == FORMAT_NAME and int(arrays["version"]) == 1
    assert arrays["p0.weights"].shape == (7, 30)


def same_library(a, b) -> bool:
    """Whether two loaded libraries hold the same entries, number for number."""
    fields = ("weights", "start_position", "start_velocity", "start_acceleration", "goal_position",
              "goal_velocity")
    return len(a) == len(b) and all(
        x.name == y.name and np.array_equal(x.augmented_state, y.augmented_state)
        and x.primitive.formulation is y.primitive.formulation and x.primitive.config == y.primitive.config
        and x.primitive.duration == y.primitive.duration
        and all(np.array_equal(getattr(x.primitive, f), getattr(y.primitive, f)) for f in fields)
        for x, y in zip(a, b))


@pytest.fixture(scope="module")
def small_library(tmp_path_factory):
    """A one-primitive library of 2 joints and 4 basis functions (about 4.6 kB)."""
    d = striking_demonstration(seed=0, duration=0.2, rate_hz=100)
    p = learn_primitive(d.t, d.position[:, :2], d.velocity[:, :2], d.acceleration[:, :2],
                        config=DmpConfig(n_basis=4))
    return save_library(tmp_path_factory.mktemp("small") / "lib.npz",
                        [LibraryEntry(p, name="x", augmented_state=np.ones(2))])


def test_every_single_byte_flip_loads_the_same_or_raises_data_format_error(tmp_path, small_library):
    data = small_library.read_bytes()
    reference = load_library(small_library)
    rng = np.random.default_rng(0)
    # Every byte with all its bits flipped, then 400 seeded (position, new value) pairs.
    flips = [(i, data[i] ^ 0xFF) for i in range(len(data))]
    flips += [(int(i), int(v)) for i, v in zip(rng.integers(0, len(data), 400), rng.integers(0, 256, 400))
              if v != data[i]]
    bad = tmp_path / "flipped.npz"
    outcomes = {"same": 0, "error": 0}
    for i, value in flips:
        damaged = bytearray(data)
        damaged[i] = value
        bad.write_bytes(bytes(damaged))
        try:
            loaded = load_library(bad)
        except DataFormatError as e:
            assert "flipped.npz" in str(e)
            outcomes["error"] += 1
            continue
        assert same_library(loaded, reference), f"byte {i} set to {value} loaded different numbers"
        outcomes["same"] += 1
    # Member data is CRC-protected; the flips that load are in fields the reader ignores (timestamps,
    # version-made-by, attributes).
    assert outcomes["error"] > 0.5 * len(flips) and outcomes["same"] > 0


def _zip_of(path, members):
    with zipfile.ZipFile(path, "w") as z:
        for name, payload in members:
            z.writestr(name, payload)
    return path


def test_archives_with_foreign_duplicate_or_unsupported_members_name_the_problem(tmp_path, primitives):
    good = save_library(tmp_path / "lib.npz", primitives)
    with zipfile.ZipFile(good) as z:
        members = [(i.filename, z.read(i)) for i in z.infolist()]
    with pytest.raises(DataFormatError, match=r"foreign.npz: member 'notes.txt' is not a \.npy array"):
        load_library(_zip_of(tmp_path / "foreign.npz", members + [("notes.txt", b"hello")]))
    with pytest.raises(DataFormatError, match=r"twice.npz: member 'count.npy' appears more than once"):
        with pytest.warns(UserWarning, match="Duplicate name"):
            _zip_of(tmp_path / "twice.npz", members + [("count.npy", members[2][1])])
        load_library(tmp_path / "twice.npz")
    with pytest.raises(DataFormatError, match=r"tail.npz: member 'count.npy' has 3 bytes after"):
        load_library(_zip_of(tmp_path / "tail.npz",
                             [(n, p + b"xyz" if n == "count.npy" else p) for n, p in members]))
    # A compression method zipfile does not know (the audit's uncaught NotImplementedError).
    data = bytearray(good.read_bytes())
    central = data.find(b"PK\x01\x02")              # the first central directory entry
    data[central + 10:central + 12] = (99).to_bytes(2, "little")   # its compression method
    with open(tmp_path / "method.npz", "wb") as f:
        f.write(data)
    with pytest.raises(DataFormatError, match="method.npz.*NotImplementedError"):
        load_library(tmp_path / "method.npz")
