"""Reports: Markdown with PNGs beside it, self-contained HTML, from sweep folders, tuning folders
and plain run logs; parameters from the sidecars; clear errors for bad inputs."""

import re

import pytest

import fakeloop
from quadhil.cli import main as cli_main
from quadhil import experiments as ex
from quadhil.experiments.report import build_report

PITCH = ex.default_gains()["pitch"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    ex.run_sweep(ex.parse_sweep_spec("cz=0.003,0.005,0.01"), out_dir=root / "sweep-cz",
                 runner=fakeloop.fake_runner, executor=ex.SerialExecutor(), window=2.0,
                 progress=False)
    ex.tune_gains("pitch", start={"kp": PITCH["kp"] / 3, "kd": PITCH["kd"] * 3}, budget=6, window=2.0,
                  runner=fakeloop.fake_runner, executor=ex.SerialExecutor(),
                  out_dir=root / "tune-pitch", progress=False, report=lambda s: None)
    return root


def test_markdown_report(runs, tmp_path):
    out = build_report([runs / "sweep-cz", runs / "tune-pitch",
                        runs / "sweep-cz" / "cz-0.003.csv"], tmp_path / "report.md")
    md = out.read_text()
    assert md.startswith("# quadhil report")
    assert "## yaw step: cz sweep" in md and "| Trial | Coefficient | RMSE (deg) |" in md
    assert "Default cz=0.005" in md and md.count("**HIL Sim #") == 1
    assert "## pitch gains tuned on the pitch step" in md and "| kp |" in md
    assert "## Runs" in md and "cz=0.003" in md and "plant overrides" in md
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert len(images) >= 4
    for rel in images:
        assert not rel.startswith("/") and (tmp_path / rel).stat().st_size > 1000


def test_html_report_is_self_contained(runs, tmp_path):
    assert cli_main(["report", str(runs), "--out", str(tmp_path / "r.md"), "--html",
                    "--title", "Drag sweeps"]) == 0
    html = (tmp_path / "r.html").read_text()
    assert html.startswith("<!DOCTYPE html>") and "<h1>Drag sweeps</h1>" in html
    assert html.count("data:image/png;base64,") >= 3 and 'class="best"' in html
    assert "tune-pitch" in html and "cz sweep" in html
    assert not (tmp_path / "r_files").exists()


def test_an_html_report_leaves_the_markdown_reports_images_beside_it(runs, tmp_path):
    md = build_report([runs / "sweep-cz"], tmp_path / "report.md")
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md.read_text())
    assert images and all((tmp_path / rel).is_file() for rel in images)
    assert cli_main(["report", str(runs / "sweep-cz"), "--out", str(tmp_path / "report.html"),
                     "--html"]) == 0
    assert all((tmp_path / rel).is_file() for rel in images), "the HTML report deleted them"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.html", "report.md",
                                                          "report_files"]


@pytest.mark.parametrize("make, match", [
    (lambda p: p / "missing", "no such file or directory"),
    (lambda p: (p / "empty").mkdir() or p / "empty", "no run logs"),
    (lambda p: (p / "x.txt").write_text("x") and p / "x.txt", "expected a run folder or a run log"),
])
def test_report_errors(tmp_path, make, match, capsys):
    target = make(tmp_path)
    assert cli_main(["report", str(target), "--out", str(tmp_path / "r.md")]) == 2
    assert match in capsys.readouterr().err
