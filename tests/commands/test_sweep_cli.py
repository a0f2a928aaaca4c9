import csv

import pytest

from autoseg_sim.cli import main


def test_sweep_writes_tables_and_pictures_and_resumes(tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text('[sweep]\nbodies = ["sphere_cap"]\nplanners = ["raster"]\noutputs = "scores"\n'
                    '[fixed]\n"surface.resolution_m" = 0.1\n[vary]\n"plan.spacing_m" = [0.07, 0.09]\n')
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    assert "2 cases (0 finished earlier, 0 failed)" in capsys.readouterr().out
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert [r["plan.spacing_m"] for r in rows] == ["0.07", "0.09"] and all(r["error"] == "" for r in rows)
    assert float(rows[0]["passes"]) > float(rows[1]["passes"])  # a wider spacing needs fewer passes
    for name in ("results.parquet", "pareto.png", "plan.spacing_m.png"):
        assert (out / name).stat().st_size > 0
    assert main(["sweep", str(spec), "--out", str(out), "--quiet"]) == 0
    assert "2 cases (2 finished earlier, 0 failed)" in capsys.readouterr().out


@pytest.mark.parametrize("text,extra,words", [
    ('[sweep]\nbodies = ["sphere_cap"]\n[vary]\n"plan.spacing_mm" = [0.1]\n', [], "unknown key 'spacing_mm'"),
    ('[sweep\n', [], "sweep file"),
    ('[sweep]\nbodies = ["sphere_cap"]\n', ["--scheduler", "tcp://127.0.0.1:1", "--workers", "2"],
     "--workers is for the local cluster"),
    ('[sweep]\nbodies = ["sphere_cap"]\n', ["--workers", "0"], "--workers must be at least 1"),
    ('[sweep]\nbodies = ["sphere_cap"]\n', ["--scheduler", "tcp://127.0.0.1:9"], "cannot reach the Dask scheduler"),
])
def test_bad_sweeps_are_refused_in_one_line(tmp_path, capsys, text, extra, words):
    spec = tmp_path / "s.toml"
    spec.write_text(text)
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out"), "--quiet", *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and "\n" not in err, err
