"""File names made from data (case, scenario and preset names) never leave --out.

Every writer that names a file from data is run on names that try to escape:
``simulate --plot`` (one figure per case, plus the observer figure) and
``reproduce`` (figures and data files named preset__scenario__case/kind).
"""

from __future__ import annotations

import json
import tomllib
from importlib import resources
from pathlib import Path

import pytest
import tomli_w

from iadrc.cli import main
from iadrc.outdir import MANIFEST, safe_name
from iadrc.report import reproduce

# a NUL in a figure title has no glyph: matplotlib warns (the title is not a file name)
pytestmark = pytest.mark.filterwarnings("ignore:Glyph 0:UserWarning")

HOSTILE_CASES = ["../../x", "/abs/x", "..", ".hidden", "nul\0byte ünï/cødé"]


def _scenario(path: Path, name: str = "short") -> Path:
    doc = {"name": name, "description": "hostile names", "duration": 0.5, "T": 0.01,
           "h": 0.001, "initial": {"z": 1.0}, "reference": {"z": 1.0},
           "case": [{"name": c} for c in HOSTILE_CASES]}
    path.write_text(tomli_w.dumps(doc), encoding="utf-8")
    return path


def _everything(root: Path) -> set[Path]:
    return {p for p in root.rglob("*")}


def _check_inside(tmp_path: Path, out: Path, before: set[Path]) -> list[str]:
    new = _everything(tmp_path) - before
    outside = [p for p in new if not p.is_relative_to(out) and not out.is_relative_to(p)]
    assert outside == [], f"written outside --out: {outside}"
    assert not Path("/abs").exists()
    written = [str(p.relative_to(out)) for p in new if p.is_file()]
    for rel in written:
        for part in Path(rel).parts:
            assert part == safe_name(Path(part).stem) + Path(part).suffix or part in (
                "figures", "data", MANIFEST) or part.startswith("."), rel
    listed = json.loads((out / MANIFEST).read_text())["files"]
    assert sorted(listed) == sorted(r for r in written if r != MANIFEST)
    return written


def test_simulate_plot_names_stay_inside_out(tmp_path, capsys):
    sc = _scenario(tmp_path / "hostile.toml")
    out = tmp_path / "a" / "b" / "out"  # ../../x from here would still be in tmp_path
    before = _everything(tmp_path)
    rc = main(["simulate", str(sc), "--controller", "iadrc", "--preset", "tuned", "--plot",
               "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    written = _check_inside(tmp_path, out, before)
    pngs = sorted(w for w in written if w.endswith(".png"))
    # one case figure and one observer figure per case, none overwriting another
    assert len(pngs) == 2 * len(HOSTILE_CASES), pngs
    assert {f"{safe_name(c)}.png" for c in HOSTILE_CASES} <= set(pngs)
    assert {"_.._x.png", "_.png", "hidden.png"} <= set(pngs)
    assert not any(p.startswith(".") for p in pngs)


def test_an_empty_case_name_is_refused(tmp_path, capsys):
    doc = tomllib.loads(_scenario(tmp_path / "s.toml").read_text(encoding="utf-8"))
    doc["case"][0]["name"] = ""
    (tmp_path / "s.toml").write_text(tomli_w.dumps(doc), encoding="utf-8")
    assert main(["simulate", str(tmp_path / "s.toml"), "--plot", "--out",
                 str(tmp_path / "out")]) == 2
    assert "case[0].name = '' is invalid: a non-empty string" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_reproduce_figure_and_data_names_stay_inside_out(tmp_path):
    sc = _scenario(tmp_path / "hostile.toml", name="../../scen")
    pre = tomllib.loads(resources.files("iadrc.presets").joinpath("tuned.toml")
                        .read_text(encoding="utf-8"))
    pre["meta"]["name"] = "/etc/../p"
    pre_path = tmp_path / "p.toml"
    pre_path.write_text(tomli_w.dumps(pre), encoding="utf-8")
    out = tmp_path / "a" / "b" / "results"
    before = _everything(tmp_path)
    rep = reproduce(out, presets=[str(pre_path)], scenarios=[str(sc)], kinds=("iadrc", "lpid"),
                    conditions=["ideal"], fmt="csv")   # a file per job, named from the inputs
    assert rep.report == out / "report.html"
    written = _check_inside(tmp_path, out, before)
    figures = sorted(w for w in written if w.startswith("figures/") and w != "figures/verdict.png")
    assert "figures/verdict.png" in written
    data = sorted(w for w in written if w.startswith("data/"))
    assert len(figures) == 2 * len(HOSTILE_CASES), figures  # case + observer figures
    stem = f"{safe_name('/etc/../p')}__{safe_name('../../scen')}"
    assert data == [f"data/{stem}__iadrc.csv", f"data/{stem}__lpid.csv"]
    assert all(Path(f).parent == Path("figures") for f in figures)


def test_a_rerun_removes_the_stale_figures_of_the_earlier_run(tmp_path, capsys):
    sc = tmp_path / "one.toml"
    sc.write_text(tomli_w.dumps({"name": "one", "description": "one case", "duration": 0.5,
                                 "T": 0.01, "h": 0.001, "case": [{"name": "only"}]}))
    out = tmp_path / "out"
    base = ["simulate", str(sc), "--controller", "lpid", "--out", str(out)]
    assert main([*base, "--plot"]) == 0
    assert (out / "only.png").is_file()
    (out / "my-notes.txt").write_text("mine")  # a user's file in an output folder
    assert main(base) == 0
    assert not (out / "only.png").exists()  # the earlier run's figure: stale, removed
    assert (out / "my-notes.txt").read_text() == "mine"
    assert sorted(json.loads((out / MANIFEST).read_text())["files"]) == [
        "metrics.json", "result.csv", "result.npz"]
    assert "Traceback" not in capsys.readouterr().err
