"""The peer bench (``python -m baselines.peers``): peers that are not set up are skipped, never
faked; its rows merge into the JSON and Markdown that ``vd-env bench --out`` writes; ``vd-env
bench --suite peers`` names the new command."""

from __future__ import annotations

import json

import pytest

from baselines import peers
from vd_env import bench
from vd_env.cli import main as vd_env_main


def test_peers_not_set_up_are_skipped_with_the_command_that_sets_them_up(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)  # no .venvs/ here
    for name in peers.PEER_CODE:
        monkeypatch.delenv(f"VD_ENV_PEER_{name.upper()}", raising=False)
    lines = []
    results = peers.run_peers_bench(log=lines.append)
    assert results["peers"] == [] and peers.markdown(results) == ""
    for name, setup in peers.SETUP.items():
        assert any(line.strip().startswith(f"{name}: not set up") and setup in line for line in lines)


def test_with_no_peer_set_up_nothing_is_written(monkeypatch, tmp_path, capsys):
    monkeypatch.chdir(tmp_path)
    for name in peers.PEER_CODE:
        monkeypatch.delenv(f"VD_ENV_PEER_{name.upper()}", raising=False)
    assert peers.main(["--out", str(tmp_path / "bench.json")]) == 1
    assert "no peer is set up" in capsys.readouterr().err
    assert not (tmp_path / "bench.json").exists()


def test_every_peer_has_our_counterpart_and_a_setup():
    assert set(peers.PEER_CODE) == set(peers.OURS_CODE) == set(peers.SETUP)


ROW = {"peer": "mpe2", "ratio": 2.0, "ours": "vd-env PettingZoo env, Carry, expert", "ours_steps_per_s": 2000.0,
       "peer_env": "mpe2 simple_spread (PettingZoo, 3 agents)", "peer_steps_per_s": 1000.0}


def test_the_peers_merge_into_the_bench_files_and_replace_their_own_table(tmp_path):
    """The library's suites, as ``vd-env bench --out`` writes them, stay; a second merge replaces
    the peers' rows and table instead of adding to them."""
    results = {"machine": {"cores": 2}, "env": [{"interface": "x", "copies": 1, "env_steps_per_s": 5.0}]}
    tables = ["| library table |\n|---|\n"]
    out = tmp_path / "bench.json"
    md = bench.write(results, tables, out)
    assert peers.merge({"peers": [ROW]}, out) == md
    assert peers.merge({"peers": [{**ROW, "ratio": 3.0}]}, out) == md
    data = json.loads(out.read_text())
    assert data["machine"] == {"cores": 2} and data["env"] == results["env"]
    assert [r["ratio"] for r in data["peers"]] == [3.0]
    text = md.read_text()
    assert text.startswith("| library table |") and text.count(peers.MARKER) == 1
    assert "| 3.00 | vd-env PettingZoo env, Carry, expert | 2,000 |" in text and "| 2.00 |" not in text


def test_a_peers_table_written_before_the_marker_is_replaced_too(tmp_path):
    """docs/bench.md as ``vd-env bench --suite ...,peers`` wrote it: the peers' table last, unmarked."""
    out = tmp_path / "bench.json"
    md = bench.write({"peers": [ROW]}, ["| library table |\n|---|\n", peers.markdown({"peers": [ROW]})], out)
    peers.merge({"peers": [{**ROW, "ratio": 3.0}]}, out)
    text = md.read_text()
    assert text.count(peers.HEADER) == 1 and "| 3.00 |" in text and "| 2.00 |" not in text
    assert text.startswith("| library table |")


def test_the_peers_merge_into_missing_files(tmp_path):
    md = peers.merge({"peers": [ROW]}, tmp_path / "new" / "bench.json")
    assert json.loads((tmp_path / "new" / "bench.json").read_text()) == {"peers": [ROW]}
    assert md.read_text().startswith(peers.MARKER + "\n| ratio |")


def test_the_machine_measured_on_is_kept_beside_the_ratios(tmp_path):
    """Ratios move between CPUs: the run records the machine, and the table says it."""
    m = peers.machine()
    assert m["cpu"] and m["llvm_cpu"] and m["cores"] >= 1
    results = {"peers": [ROW], "peers_machine": m}
    md = peers.merge(results, tmp_path / "bench.json")
    assert json.loads((tmp_path / "bench.json").read_text())["peers_machine"] == m
    assert md.read_text().rstrip().endswith(f"Measured on {m['cpu']} (numba's target {m['llvm_cpu']}), "
                                            f"{m['cores']} cores.")


def test_a_file_that_is_not_a_bench_json_is_refused(tmp_path):
    out = tmp_path / "bench.json"
    out.write_text("[1, 2]\n")
    with pytest.raises(ValueError, match=r"--out .*bench.json: not a bench JSON"):
        peers.merge({"peers": [ROW]}, out)
    assert out.read_text() == "[1, 2]\n"


def test_vd_env_bench_refuses_the_peers_suite_naming_the_new_command(tmp_path, capsys):
    assert vd_env_main(["bench", "--quick", "--suite", "planner,peers", "--out", str(tmp_path / "b.json")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "python -m baselines.peers" in err[0] and err[0].startswith("vd-env: error:")
    assert not (tmp_path / "b.json").exists()
