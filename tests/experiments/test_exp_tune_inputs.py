"""`quadhil tune`'s bad input: each a one-line error with exit 2, found before the target is
asked or anything flies, and nothing written."""

import pytest

from quadhil.cli import experiments as ce
from quadhil.cli import main as cli_main
from quadhil import experiments as ex

NO_BOARD = "/dev/nonexistent-tty"       # reaching the target would exit 3, not 2
PITCH_KP = ex.default_gains()["pitch"]["kp"]


def never_runs(task, log_path):
    raise AssertionError(f"{task.name} flew despite bad input")


@pytest.fixture
def reference_files(tmp_path):
    no_column = tmp_path / "no-column.csv"
    no_column.write_text("t_s,x_m\n0,0\n0.01,0.1\n")
    still = tmp_path / "still.csv"
    still.write_text("t_s,pitch_rad\n0,0\n0.01,0\n0.02,0\n")
    return {"missing": tmp_path / "missing.csv", "folder": tmp_path, "no-column": no_column,
            "still": still}


@pytest.mark.parametrize("argv, match", [
    (["--axis", "x", "--loops", "pitch,wing"], "--loops: unknown loop 'wing'; loops are roll"),
    (["--axis", "x", "--loops", "pitch,pos_x,pitch"], "--loops: pitch is listed twice"),
    (["--axis", "pitch", "--loop", "pitch", "--loops", "pitch"], "--loop and --loops exclude"),
    (["--axis", "z", "--loops", "pitch,pos_x"], "--axis z: in sequence each loop flies its own "
                                                "step (pitch on pitch, pos_x on x)"),
    (["--axis", "pitch", "--robust", "--reference", "{missing}"],
     "--robust and --reference exclude each other"),
    (["--axis", "pitch", "--reference", "{missing}"], "missing.csv: cannot read: No such file"),
    (["--axis", "pitch", "--reference", "{folder}"], "cannot read: Is a directory"),
    (["--axis", "pitch", "--reference", "{no-column}"],
     "no-column.csv: line 1: no column 'pitch_rad' (columns: t_s, x_m)"),
    (["--axis", "pitch", "--reference", "{no-column}", "--ref-column", "y_m"],
     "no column 'y_m'"),
    (["--axis", "pitch", "--reference", "{still}"], "column 'pitch_rad': trace never moves"),
    (["--axis", "pitch", "--reference", "{no-column}", "--objective", "rmse"],
     "--reference: the cost is the RMSE to the recorded trace and nothing else"),
    (["--axis", "x", "--loops", "pitch,pos_x", "--reference", "{no-column}", "--strategy",
      "sequential"], "--reference is one recorded step: the loops are tuned jointly"),
    (["--axis", "pitch", "--ref-column", "pitch_rad"], "--ref-column needs --reference"),
    (["--axis", "pitch", "--start", "kp=1"], "start pitch.kp = 1 is outside its bounds"),
    (["--axis", "pitch", "--start", "kp=5000"],
     "--start pitch.kp = 5000.0 is outside the firmware's range [0, 3000] us/rad"),
    (["--axis", "x", "--loops", "pitch,pos_x", "--start", "pos_x.out_limit=2"],
     "--start pos_x.out_limit = 2.0 is outside the firmware's range [0, 1.5] rad"),
    (["--axis", "x", "--loops", "pitch,pos_x", "--start", "kp=200"],
     "--start kp: 2 loops are tuned; name the loop, e.g. pitch.kp"),
    (["--axis", "pitch", "--bounds", "kp=0.1:20"],
     f"--bounds pitch.kp: the high bound {20 * PITCH_KP:g} is above the firmware's limit 3000 us/rad"),
    (["--axis", "pitch", "--bounds", "pos_x.kp=0.5:2"], "--bounds pos_x.kp: not a tuned gain"),
])
def test_bad_input_is_one_line_exit_2_before_anything(argv, match, reference_files, tmp_path,
                                                      monkeypatch, capsys):
    monkeypatch.setattr(ce, "RUNNER", never_runs)
    argv = [a.format(**{k: str(v) for k, v in reference_files.items()}) for a in argv]
    out = tmp_path / "out"
    rc = cli_main(["tune", *argv, "--target", NO_BOARD, "--out", str(out), "-q"])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert match in err and err.count("\n") == 1, err
    assert not out.exists()


def test_the_api_checks_the_same(tmp_path):
    """tune_gains itself refuses what the CLI does (one check, two callers)."""
    kw = dict(runner=never_runs, out_dir=tmp_path / "out", progress=False)
    with pytest.raises(ex.ExperimentError, match="--loops: pitch is listed twice"):
        ex.tune_gains("x", loops=["pitch", "pitch"], **kw)
    with pytest.raises(ex.ExperimentError, match="--robust and --reference exclude"):
        ex.tune_gains("pitch", robust=True, reference=tmp_path / "r.csv", **kw)
    with pytest.raises(ex.ExperimentError, match="outside the firmware's range"):
        ex.tune_gains("pitch", start={"ki": -1.0}, **kw)
    assert not (tmp_path / "out").exists()
