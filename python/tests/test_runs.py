"""dtzoo.runs and dtzoo.episodes: the run store as tables of columns, equal to what the
store holds (read here with sqlite3) and to `dtzoo runs --json`; bad input named."""
import json
import os
import sqlite3
import subprocess
from pathlib import Path

import pytest

import dtzoo

ROOT = Path(__file__).resolve().parents[2]
DTZOO = os.environ.get("DTZOO_BIN", str(ROOT / "target" / "release" / "dtzoo"))


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    d = tmp_path_factory.mktemp("runs")
    for acting in ([], ["--acting", "paper", "--sample", "--seed", "4"]):
        subprocess.run([DTZOO, "eval", "--model", "medium", "--suite", "pogema-mazes:2:a8,16",
                        "--data-dir", str(d), *acting], check=True, capture_output=True)
    return d


def test_runs_are_the_stores(data):
    table = dtzoo.runs(data)
    listed = json.loads(subprocess.run([DTZOO, "runs", "--data-dir", str(data), "--json"], check=True,
                                       capture_output=True, text=True).stdout)
    assert list(table)[:5] == ["id", "model", "variant", "suite", "acting"]
    assert table["id"] == [r["id"] for r in listed]
    assert table["suite"] == [r["suite"] for r in listed]
    assert table["acting"] == ["decentralised", "paper, --sample true, --seed 4"]
    assert len({len(c) for c in table.values()}) == 1


def test_episodes_are_the_stores(data):
    table = dtzoo.episodes(2, data)
    assert list(table)[:3] == ["episode", "instance", "agents"]
    rows = sqlite3.connect(data / "runs.db").execute(
        "SELECT episode, instance, agents, csr, soc, makespan FROM episodes WHERE run = 2 ORDER BY episode").fetchall()
    assert list(zip(table["episode"], table["instance"], table["agents"], table["CSR"], table["SoC"],
                    table["makespan"])) == rows
    assert len(rows) == 4 and all(type(v) is int for v in table["SoC"])


def test_bad_input_is_named(data, tmp_path):
    with pytest.raises(ValueError, match="run"):
        dtzoo.episodes(99, data)
    with pytest.raises(ValueError, match="run"):
        dtzoo.episodes("2", data)
    with pytest.raises(FileNotFoundError, match="data_dir"):
        dtzoo.runs(tmp_path / "nothing")
    (tmp_path / "runs.db").write_bytes(b"not a database at all" * 100)
    with pytest.raises(ValueError, match="data_dir"):
        dtzoo.runs(tmp_path)
