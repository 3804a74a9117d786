"""dtzoo.Batches: a training run's batches as numpy arrays, as `dtzoo train` reads
them. Checked against the store itself, read with sqlite3: every batch row is a chunk
of a stored trajectory (its actions and its observation bits), one epoch and the
validation split hold every chunk once, and a step's batch is the same whenever it is
asked for."""
import collections
import os
import sqlite3
import subprocess
from pathlib import Path

import numpy as np
import pytest

import dtzoo

ROOT = Path(__file__).resolve().parents[2]
DTZOO = os.environ.get("DTZOO_BIN", str(ROOT / "target" / "release" / "dtzoo"))


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    data = tmp_path_factory.mktemp("data")
    subprocess.run([DTZOO, "--data-dir", str(data), "collect", "--recipe", "tiny",
                    "--expert", "lacam-first", "--json"], check=True, capture_output=True)
    return data / "stores" / "tiny.db"


def stored_chunks(db, k, f):
    """Every trajectory cut into chunks of k steps: (actions, paper planes) of each."""
    out = []
    con = sqlite3.connect(db)
    for actions, obs in con.execute("SELECT actions, observations FROM trajectories ORDER BY id"):
        per_step = (4 * f * f + 7) // 8
        bits = np.unpackbits(np.frombuffer(obs, np.uint8).reshape(len(actions), per_step),
                             axis=1, bitorder="little")[:, :4 * f * f]
        planes = bits.reshape(len(actions), 4, f, f).astype(np.float32)
        for start in range(0, len(actions), k):
            out.append(key(np.frombuffer(actions, np.uint8)[start:start + k], planes[start:start + k]))
    return out


def key(actions, planes):
    return (tuple(int(a) for a in actions), planes.tobytes())


def rows(batch):
    """Each row of a batch as a stored chunk's key (its real steps), padding checked."""
    out = []
    for obs, actions, mask in zip(batch["observations"], batch["actions"], batch["mask"]):
        n = int(mask.sum())
        assert mask[:n].all() and not mask[n:].any()
        assert not obs[n:].any() and not actions[n:].any(), "padding is zeros"
        out.append(key(actions[:n], obs[:n, :4]))
    return out


def test_batches_are_the_stores_chunks_in_the_trainers_order(store):
    b = dtzoo.Batches("tiny", str(store))
    first = b.batch(0)
    size, k = first["actions"].shape
    f = first["observations"].shape[-1]
    assert (size, k, f, len(b)) == (16, 16, 10, 150)
    assert first["observations"].shape == (16, 16, 4, 10, 10)
    assert first["observations"].dtype == np.float32 and first["actions"].dtype == np.int64
    assert first["returns_to_go"].shape == (16, 16) and first["mask"].dtype == np.bool_
    steps = -(-b.train_chunks // size)
    epoch = [r for s in range(steps) for r in rows(b.batch(s))][:b.train_chunks]
    held = rows(b.validation(0, b.validation_chunks))
    assert b.validation_chunks > 0
    assert collections.Counter(epoch + held) == collections.Counter(stored_chunks(store, k, f))
    later = b.batch(37)
    again = dtzoo.Batches("tiny", str(store)).batch(37)
    for name in later:
        np.testing.assert_array_equal(later[name], again[name])
    assert not np.array_equal(b.batch(38)["actions"], later["actions"])


def test_bad_arguments_name_themselves(store):
    with pytest.raises(ValueError, match="variant"):
        dtzoo.Batches("no-such-variant", str(store))
    with pytest.raises(ValueError, match="no-such.db"):
        dtzoo.Batches("tiny", str(store.parent / "no-such.db"))
    with pytest.raises(IndexError, match="150"):
        dtzoo.Batches("tiny", str(store)).batch(150)
