"""``forcetopo reproduce``: --from-data on an exported tiny reproduction (subprocess), one
end-to-end run of a tiny budget continuing a copied reproduction, and one-line errors."""

import json
import os
import shutil
import subprocess
import sys

import pytest

from forcetopo.reproduce.claims import CLAIMS


def forcetopo(*args, cwd=None):
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run([sys.executable, "-m", "forcetopo", *map(str, args)],
                          capture_output=True, text=True, env=env, cwd=cwd, timeout=900)


@pytest.fixture(scope="module")
def exported(tiny_reproduction, tmp_path_factory):
    from forcetopo.reproduce.export import export_reproduction

    out = tmp_path_factory.mktemp("cli-export") / "tiny"
    export_reproduction(tiny_reproduction, out, resamples=3)
    return out


def test_from_data_draws_figures_and_prints_claims(exported, tmp_path):
    figs = tmp_path / "figs"
    r = forcetopo("reproduce", "--from-data", exported, "--figures-out", figs)
    assert r.returncode == 0, r.stderr
    for cid in CLAIMS:
        assert cid in r.stdout
    assert "claims: " in r.stdout and f"figures: {figs}" in r.stdout
    names = sorted(p.name for p in figs.iterdir())
    for stem in ("fig1", "fig2", "fig3", "fig4", "fig5", "fig6", "rho_c"):
        assert f"{stem}.png" in names and f"{stem}.pdf" in names
        assert (figs / f"{stem}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "Traceback" not in r.stderr


@pytest.mark.parametrize("args, message", [
    (["--from-data", "{missing}", "--no-figures"], "is not a directory"),
    (["--from-data", "{data}"], "needs --figures-out"),
    (["--from-data", "{data}", "--budget", "quick", "--no-figures"], "drop --budget"),
    (["--budget", "quick"], "give --out"),
    (["--out", "x"], "give --budget"),
    (["--budget", "huge", "--out", "x"], "invalid choice"),
    (["--budget", "quick", "--out", "{tmp}/r", "--data-out", "{tmp}/r/data"],
     "lies inside --out"),
])
def test_errors_are_one_line(exported, tmp_path, args, message):
    args = [a.format(missing=tmp_path / "nope", data=exported, tmp=tmp_path) for a in args]
    r = forcetopo("reproduce", *args)
    assert r.returncode == 2
    assert r.stderr.startswith("Error: ") and r.stderr.count("\n") == 1, r.stderr
    assert message in r.stderr


@pytest.mark.slow  # a tiny budget run twice (~30 s of CPU)
def test_end_to_end_tiny_budget_continues_a_reproduction(tiny_reproduction, tmp_path,
                                                         monkeypatch, capsys):
    from reproduction_cases import TINY_BUDGET

    from forcetopo.cli import main
    from forcetopo.ensemble import read_summary
    from forcetopo.reproduce import plan

    monkeypatch.setitem(plan.BUDGETS, "tiny", TINY_BUDGET)
    run = tmp_path / "run"
    shutil.copytree(tiny_reproduction, run)
    # one realization is missing: the run must simulate it again
    for name in ("r0001.h5", "r0001.measures.h5", "summary.h5"):
        (run / "systems" / "mono-kinetic" / name).unlink()
    before = read_summary(tiny_reproduction / "systems" / "mono-kinetic")
    data = tmp_path / "data"
    argv = ["reproduce", "--budget", "tiny", "--out", str(run), "--data-out", str(data),
            "--workers", "1", "--resamples", "3", "--quiet", "--no-figures"]
    assert main(argv) == 0
    out, err = capsys.readouterr()
    assert "budget tiny:" in err and "expected: about" in err
    assert (run / "systems" / "mono-kinetic" / "r0001.measures.h5").exists()
    after = read_summary(run / "systems" / "mono-kinetic")
    assert after.rho_c_z == before.rho_c_z or (after.rho_c_z != after.rho_c_z
                                              and before.rho_c_z != before.rho_c_z)
    assert (run / "rho_c.csv").exists()
    for name in ("rho_c.csv", "claims.json", "reproduction.json",
                 "systems/poly-kinetic/summary.h5", "systems/poly-kinetic/snapshots.h5",
                 "mu/mu=0.1/summary.h5", "size/n=120/summary.h5"):
        assert (data / name).exists(), name
    info = json.loads((data / "reproduction.json").read_text())
    assert info["budget"]["name"] == "tiny" and len(info["plan"]) == 7
    assert info["command"].startswith("forcetopo reproduce") or info["command"]
    assert "claims: " in out and f"exported data: {data}" in out
    claims = json.loads((data / "claims.json").read_text())["claims"]
    # a rerun has nothing left to simulate and gives the same claims
    assert main(argv) == 0
    capsys.readouterr()
    assert json.loads((data / "claims.json").read_text())["claims"] == claims


def _tree_state(root):
    return sorted((p.relative_to(root).as_posix(), p.stat().st_size, p.stat().st_mtime_ns)
                  for p in root.rglob("*"))


@pytest.mark.parametrize("option", ["--data-out", "--figures-out"])
def test_unwritable_output_refused_before_anything_runs(tmp_path, option):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory\n")
    args = {"--data-out": tmp_path / "data", "--figures-out": tmp_path / "figs"}
    args[option] = blocker / "sub"
    r = forcetopo("reproduce", "--budget", "quick", "--out", tmp_path / "run", "--quiet",
                  *(x for kv in args.items() for x in kv))
    assert r.returncode == 2
    assert r.stderr.startswith("Error: ") and r.stderr.count("\n") == 1, r.stderr
    assert f"{option} " in r.stderr and "cannot be created" in r.stderr
    assert not (tmp_path / "run").exists()  # no ensemble was started
    assert blocker.read_text() == "not a directory\n"


def test_out_of_another_budget_refused_with_a_fix_reproduce_has(tiny_reproduction, tmp_path):
    before = _tree_state(tiny_reproduction)
    r = forcetopo("reproduce", "--budget", "quick", "--out", tiny_reproduction,
                  "--data-out", tmp_path / "data", "--quiet")
    assert r.returncode == 2
    assert r.stderr.startswith("Error: ") and r.stderr.count("\n") == 1, r.stderr
    assert "n=60" in r.stderr and "budget quick's n=150" in r.stderr
    assert "--n " not in r.stderr  # forcetopo reproduce has no --n option
    assert "choose another --out" in r.stderr
    assert _tree_state(tiny_reproduction) == before
    assert not (tmp_path / "data").exists()


def test_out_of_a_known_budget_names_it(tmp_path):
    from forcetopo.reproduce.pipeline import check_budget
    from forcetopo.reproduce.plan import BUDGETS
    from forcetopo.errors import InputError

    made = tmp_path / "run" / "systems" / "poly-kinetic"
    made.mkdir(parents=True)
    (made / "manifest.json").write_text(json.dumps(
        {"parameters": {"config": {"n": 150, "vc": 4e-4}}}))
    check_budget(BUDGETS["quick"], tmp_path / "run")  # the same sizes: nothing to say
    with pytest.raises(InputError, match="rerun with --budget quick"):
        check_budget(BUDGETS["machine"], tmp_path / "run")


def test_data_out_holding_another_run_refused(tiny_reproduction, tmp_path):
    # --data-out pointing at a run directory would overwrite its summaries and rho_c.csv
    before = _tree_state(tiny_reproduction)
    r = forcetopo("reproduce", "--budget", "quick", "--out", tmp_path / "run",
                  "--data-out", tiny_reproduction, "--quiet")
    assert r.returncode == 2
    assert r.stderr.startswith("Error: ") and r.stderr.count("\n") == 1, r.stderr
    assert "holds ensembles of a run" in r.stderr
    assert _tree_state(tiny_reproduction) == before
    assert not (tmp_path / "run").exists()


def test_export_api_refuses_a_run_directory_as_destination(tiny_reproduction, tmp_path):
    from forcetopo.errors import InputError
    from forcetopo.reproduce.export import export_reproduction

    other = tmp_path / "other-run" / "systems" / "poly-kinetic"
    other.mkdir(parents=True)
    (other / "manifest.json").write_text("{}")
    (other / "summary.h5").write_bytes(b"not replaced")
    with pytest.raises(InputError, match="holds ensembles of a run"):
        export_reproduction(tiny_reproduction, tmp_path / "other-run", resamples=0)
    assert (other / "summary.h5").read_bytes() == b"not replaced"
