"""gmapp bench: the tables, the paper's figures beside gmapp's, the JSON of every trial, the checks
of its options. Run by ctest (cli.pytest) with GMAPP_CLI=<the gmapp executable>."""

import json
import os

import pytest

from gmapp_cli import run

# A ball beside a 0.6 m line, 20 s time limit: trials end in about a second even under ASan.
NEAR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "near_goal.json")



def test_table1_prints_the_paper_beside_gmapp_and_writes_every_trial(tmp_path):
    f = tmp_path / "b.json"
    p = run("bench", "table1", "--scenes", NEAR, "--devices", "cpu", "--steps", "20,40", "--trials", "2",
            "--plan-time", "fixed:5", "--json", str(f))
    assert "### Table I" in p.stdout
    rows = [l for l in p.stdout.splitlines() if l.startswith("| " + NEAR + " |")]
    assert len(rows) == 2 and "| 2 | cpu | 20 |" in rows[0]
    j = json.loads(f.read_text())
    assert j["complete"] is True
    cases = j["cases"]
    assert [(c["scene"], c["device"], c["steps"], c["agents"]) for c in cases] == [(NEAR, "cpu", 20, 2), (NEAR, "cpu", 40, 2)]
    for c in cases:
        assert [t["variation"] for t in c["trials"]] == [0, 1]
        assert "t_c_ms" not in c, "a fixed plan time keeps the wall times out of the JSON"
        lo, hi = c["success_ci95"]
        assert 0 <= lo <= c["success_rate"] <= hi <= 1
    table = j["tables"][0]
    # The success column: the rate and its 95 % Wilson score interval.
    success = table["rows"][0][table["columns"].index("success")]
    lo, hi = cases[0]["success_ci95"]
    assert success == "%.0f %% (%.0f–%.0f %%)" % (100 * cases[0]["success_rate"], 100 * lo, 100 * hi)
    assert table["columns"][:4] == ["scene", "N_a", "device", "N_k"] and len(table["rows"]) == 2
    # Neither the scene nor N_k 20 and 40 are in the paper: its columns say so.
    assert table["rows"][0][table["columns"].index("paper T_C (ms)")] == "–"
    lines = [l for l in p.stderr.splitlines() if l.startswith("gmapp bench: trial")]
    assert len(lines) == 4 and lines[-1].endswith("about 0.0 s left")


def test_a_fixed_plan_time_repeats_and_jobs_give_the_same_trials(tmp_path):
    args = ["bench", "table1", "--scenes", NEAR, "--devices", "cpu", "--steps", "50", "--trials", "3", "--plan-time",
            "fixed:5", "--quiet"]
    one, two = tmp_path / "1.json", tmp_path / "2.json"
    run(*args, "--json", str(one))
    run(*args, "--jobs", "2", "--json", str(two))
    a, b = json.loads(one.read_text()), json.loads(two.read_text())
    assert a["cases"] == b["cases"] and a["tables"] == b["tables"]
    again = tmp_path / "3.json"
    run(*args, "--json", str(again))
    assert json.loads(again.read_text()) == a, "the same command prints the same JSON"
    assert "fixed plan time" in a["tables"][0]["rows"][0][5]


def test_the_paper_columns_and_the_ratio_for_the_papers_n_k():
    p = run("bench", "table1", "--scenes", "cluttered", "--devices", "cpu", "--steps", "50", "--trials", "1", "--quiet")
    row = [l for l in p.stdout.splitlines() if l.startswith("| cluttered |")][0].split("|")
    assert "401.98 ± 21.81" in row[9]  # the paper's CPU T_C for Cluttered, N_k 50
    assert row[11].strip().endswith("×")


@pytest.mark.parametrize(
    "args, message",
    [
        (["table3"], "what must be table1, table2, fig6 or all"),
        (["table1", "--devices", "tpu"], "--devices: 'tpu' is not cpu or cuda"),
        (["table1", "--steps", "1"], "--steps: N_k must be in"),
        (["table1", "--devices", "cpu", "--jobs", "2"], "--plan-time fixed:MS"),
        (["table1", "--scenes", "nope"], "scene 'nope' is neither a built-in scene"),
        (["table2", "--planners", "x", "--scenes", "complex"], "unknown planner 'x'"),
        (["table1", "--json", "/nonexistent-dir/b.json"], "--json: cannot write"),
        (["table1", "--agents", "5000"], "--agents must be in [1, 4096] (table1's N_a, agents of planner multi), got 5000"),
        (["table1", "--agents", "0"], "--agents must be in [1, 4096]"),
    ],
)
def test_bad_options_are_refused_before_any_trial(args, message):
    p = run("bench", *args, check=False)
    assert p.returncode == 2 and message in p.stderr, p.stderr
    assert "gmapp bench: trial" not in p.stderr
