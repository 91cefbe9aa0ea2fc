"""The command line: outputs that read back with the documented columns, and bad input → one line, exit 2."""

import csv

import numpy as np
import pyarrow.parquet as pq
import pytest
from PIL import Image

from fishmotion import get_species
from fishmotion.cli import main
from fishmotion.exporters.table import COLUMNS

MOTIONS = ["cruise", "burst", "glide", "brake"]


@pytest.mark.parametrize("motion", MOTIONS)
def test_csv_reads_back(tmp_path, motion):
    out = tmp_path / f"{motion}.csv"
    assert main(["motion", motion, "--out", str(out), "--seconds", "2", "--fps", "10"]) == 0
    with open(out, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == COLUMNS
    assert len(rows) == 21 * 17  # frames t = 0 … 2 s, 17 points each
    trout = get_species("rainbow-trout")
    first = [r for r in rows if r["time_s"] == "0"]
    assert [int(r["point"]) for r in first] == list(range(17))
    # SI units: the tail tip lies one body length (less the wave's sway) behind the head tip, in metres
    tail = np.array([float(first[-1][k]) for k in ("x_m", "y_m", "z_m")])
    assert np.linalg.norm(tail) == pytest.approx(trout.length_m, rel=0.05)
    assert float(first[0]["speed_mps"]) == pytest.approx(trout.cruise_speed_mps)
    assert {r["motion"] for r in rows} == {motion}
    assert set(tmp_path.iterdir()) == {out}  # no temporary file left behind


def test_parquet_reads_back(tmp_path):
    out = tmp_path / "turn.parquet"
    assert main(["motion", "c-turn", "--angle", "150", "--side", "right", "--out", str(out),
                 "--seconds", "3", "--fps", "20"]) == 0
    table = pq.read_table(out)
    assert tuple(table.column_names) == COLUMNS
    assert table.num_rows == 61 * 17
    heading = table.column("heading_deg").to_numpy()
    assert heading[-1] == pytest.approx(-150, abs=0.5)
    assert set(table.column("stage").to_pylist()) >= {"prepare", "bend", "tail", "recover", "cruise"}
    assert pq.ParquetFile(out).num_row_groups == 61  # streamed frame by frame


def test_heading_is_unwrapped(tmp_path):
    out = tmp_path / "u.parquet"
    # a 180° left turn ends at +180 exactly where a folded angle would flip to −180
    assert main(["motion", "c-turn", "--angle", "180", "--out", str(out), "--seconds", "3"]) == 0
    heading = pq.read_table(out).column("heading_deg").to_numpy()
    assert np.abs(np.diff(heading)).max() < 90 and heading.min() > -1.0
    assert heading[-1] == pytest.approx(180, abs=0.5)


def test_species_option_and_listing(tmp_path, capsys):
    assert main(["species"]) == 0
    listing = capsys.readouterr().out
    assert "rainbow-trout" in listing and "goldfish" in listing and "european-eel" in listing
    out = tmp_path / "eel.csv"
    assert main(["motion", "cruise", "--species", "european-eel", "--out", str(out), "--seconds", "1"]) == 0
    t = _read(out)
    eel = get_species("european-eel")
    assert set(t["species"]) == {"european-eel"}
    np.testing.assert_allclose(t["speed_mps"], eel.cruise_speed_mps, rtol=1e-12)
    first = np.stack([t[a][:17] for a in ("x_m", "y_m", "z_m")], axis=1)  # the first frame's midline
    np.testing.assert_allclose(np.linalg.norm(np.diff(first, axis=0), axis=1).sum(), eel.length_m, rtol=1e-9)
    assert eel.length_m > 2 * get_species("rainbow-trout").length_m  # an eel's body, not a trout's


def test_scenarios_lists_every_shipped_scenario_as_its_file_says(capsys):
    from fishmotion.tank.scenario import read_scenario_file, scenario_names

    assert main(["scenarios"]) == 0
    rows = {line.split()[0]: line for line in capsys.readouterr().out.splitlines()[1:]}
    assert set(rows) == set(scenario_names()) >= {"paper-fig13", "paper-50", "large-10k", "large-100k"}
    assert rows["paper-fig13"].split()[1:2] == ["100"] and rows["large-100k"].split()[1:2] == ["100,000"]
    for name, line in rows.items():
        _, model = read_scenario_file(name)
        columns = line.split()  # name, fish, x × y × z, obstacles, seconds, description
        assert columns[7:9] == [str(len(model.obstacles)), f"{model.run.seconds:g}"]
        assert line.endswith(model.description)


@pytest.mark.parametrize(
    "args, message",
    [
        (["motion", "swim", "--out", "{dir}/x.csv"], "unknown motion 'swim'"),
        (["motion", "glide", "--species", "shark", "--out", "{dir}/x.csv"], "unknown species 'shark'"),
        (["motion", "glide", "--seconds", "0", "--out", "{dir}/x.csv"],
          "--seconds must be a positive finite number, got 0"),
        (["motion", "glide", "--seconds", "-2", "--out", "{dir}/x.csv"],
          "--seconds must be a positive finite number, got -2"),
        (["motion", "glide", "--seconds", "nan", "--out", "{dir}/x.csv"],
          "--seconds must be a positive finite number, got nan"),
        (["motion", "glide", "--fps", "0", "--out", "{dir}/x.csv"], "--fps must be between 0.1 and 1000, got 0"),
        (["motion", "glide", "--fps", "abc", "--out", "{dir}/x.csv"], "'abc' is not a valid float"),
        (["motion", "glide", "--out", "{dir}/x.txt"], "unknown output suffix '.txt'"),
        (["motion", "glide", "--out", "{dir}/missing/x.csv"], "missing' does not exist"),
        (["motion", "glide", "--seed", "-1", "--out", "{dir}/x.csv"], "--seed must be a whole number ≥ 0, got -1"),
        (["motion", "glide", "--fps", "1e-310", "--out", "{dir}/x.csv"],
          "--fps must be between 0.1 and 1000, got 1e-310"),
        (["motion", "glide", "--fps", "5000", "--out", "{dir}/x.csv"], "--fps must be between 0.1 and 1000, got 5000"),
        (["motion", "glide", "--seconds", "1e308", "--out", "{dir}/x.csv"], "--seconds must be at most 86400"),
        (["motion", "glide"], "Missing option '--out'"),
        (["figure", "fig99", "--out", "{dir}/x.png"], "unknown figure 'fig99'"),
        (["demo", "--out", "{dir}/x.csv"], "--out must end in .mp4, .gif, .png"),
        (["demo", "--out", "{dir}/x.glb"], "--out must end in .mp4, .gif, .png"),
        (["demo", "--fps", "100000", "--out", "{dir}/x.mp4"], "--fps must be between 0.1 and 1000, got 100000"),
        (["demo", "--seconds", "1e9", "--out", "{dir}/x.mp4"], "--seconds must be at most 86400"),
        (["figure", "speed", "--out", "{dir}/x.jpg"], "figures are PNG files"),
        (["demo", "--seconds", "0.5", "--still", "{dir}/s.jpg", "--out", "{dir}/x.mp4"],  # a still is a PNG
          "a still is saved as PNG"),
        (["demo", "--seconds", "0.5", "--still", "{dir}/s.png", "--out", "{dir}/x.png"],  # a sheet has no still
          "with a snapshot sheet (.png) out, leave it out"),
        (["demo", "--seconds", "0.5", "--camera", "follow", "--out", "{dir}/x.png"],  # a sheet has its own views
          "--camera: a sheet of snapshots (.png) has its own views; leave it out"),
        (["motion", "c-turn", "--side", "up", "--out", "{dir}/x.csv"],
          "side must be left or right (or 1 or -1), got 'up'"),
        (["motion", "l-turn", "--angle", "30", "--out", "{dir}/x.csv"],
          "--angle for l-turn must be between 45 and 120 degrees, got 30"),
        (["demo", "--size", "²x120", "--out", "{dir}/x.mp4"],  # str.isdigit takes "²"; int() does not
          "--size must look like 1280x720, got '²x120'"),
        (["demo", "--seconds", "0.5", "--fish", "5", "--camera", "follow:-1", "--out", "{dir}/x.mp4"],
          "the fish after ':' must be a whole number ≥ 0"),
        # the camera is checked first, before the scenario (here missing) is read
        (["demo", "{dir}/missing.toml", "--camera", "orbit:2", "--out", "{dir}/x.mp4"], "only follow takes a fish"),
        (["demo", "--seconds", "0.5", "--fish", "5", "--camera", "orbit:2", "--out", "{dir}/x.mp4"],
          "only follow takes a fish"),
    ],
)
def test_bad_input_one_line_exit_2_nothing_written(tmp_path, capsys, args, message):
    argv = [a.format(dir=tmp_path) for a in args]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("fishmotion: error: ") and message in err
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_gestures_file_replaces_key_frames(tmp_path):
    import pyarrow.csv as pacsv

    bent = ", ".join(["-10"] * 15 + ["0", "0"])
    (tmp_path / "brake.toml").write_text(f"[gestures]\nbend = [{bent}]\nstopped = [{bent}]\n")
    mine, shipped = tmp_path / "mine.csv", tmp_path / "shipped.csv"
    assert main(["motion", "brake", "--gestures", str(tmp_path / "brake.toml"), "--out", str(mine)]) == 0
    assert main(["motion", "brake", "--out", str(shipped)]) == 0
    a = pacsv.read_csv(mine).column("z_m").to_numpy()
    b = pacsv.read_csv(shipped).column("z_m").to_numpy()
    # the shipped brake bends the tail toward the fish's left (−Z_w); these key frames bend it right
    assert a[-1] > 0 > b[-1]


def test_out_that_is_a_directory_exit_2(tmp_path, capsys):
    (tmp_path / "d.csv").mkdir()
    assert main(["motion", "glide", "--out", str(tmp_path / "d.csv")]) == 2
    assert "is a directory" in capsys.readouterr().err
    assert [p.name for p in tmp_path.iterdir()] == ["d.csv"]


def test_binary_gestures_file_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b"\xff\xfe\x00garbage")
    assert main(["motion", "brake", "--gestures", str(bad), "--out", str(tmp_path / "x.csv")]) == 2
    assert "UTF-8" in capsys.readouterr().err


@pytest.mark.parametrize("text, message", [
    ("[gestures]\nbend = [1, 2]\n", "brake gesture 'bend' needs 17 numbers (degrees), got 2"),
    ("not toml [", "not valid TOML"),
    ("[other]\nx = 1\n", "needs one [gestures] table and nothing else"),
    ("[gestures]\nunrelated = [" + ", ".join(["0"] * 17) + "]\n", "lacks gesture 'bend' used by brake"),
])
def test_bad_gestures_file_exit_2(tmp_path, capsys, text, message):
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    out = tmp_path / "x.csv"
    assert main(["motion", "brake", "--gestures", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"fishmotion: error: gestures file {bad}: ") and message in err
    assert not out.exists()


@pytest.mark.parametrize("name", ["envelope", "controllable-wave", "speed", "trajectories"])
def test_each_figure_command_writes_a_drawn_png(tmp_path, name):
    out = tmp_path / f"{name}.png"
    assert main(["figure", name, "--out", str(out)]) == 0
    with Image.open(out) as im:
        assert im.width > 500 and im.height > 400
        assert len(np.unique(np.asarray(im.convert("L")))) > 20  # something was drawn


def test_a_sigterm_whose_interrupt_was_lost_still_ends_the_run_cleanly(tmp_path, capsys, monkeypatch):
    """A SIGTERM's KeyboardInterrupt raised while numba compiles (inside an LLVM callback) is dropped: the flag the
    handler sets ends the run at the next frame — exit 130, nothing written — and an error it caused instead is an
    interruption too."""
    import fishmotion.cli as cli_module

    out = tmp_path / "clip.csv"
    args = ["motion", "c-turn", "--seconds", "1", "--out", str(out)]
    assert main(args) == 0 and out.exists()  # the run itself is fine
    out.unlink()
    capsys.readouterr()
    monkeypatch.setattr(cli_module, "_terminated", True)
    assert main(args) == 130
    assert capsys.readouterr().err == "fishmotion: interrupted\n"  # one line (click's Abort began with a blank one)
    assert list(tmp_path.iterdir()) == []

    def broken(*args, **kwargs):
        raise OSError("the compiler was interrupted")

    monkeypatch.setattr(cli_module.cli, "main", broken)
    assert main(args) == 130
    monkeypatch.setattr(cli_module, "_terminated", False)
    assert main(args) == 2  # the same error with no SIGTERM: one line, exit 2


def test_gestures_file_naming_a_gesture_the_motion_lacks_exit_2(tmp_path, capsys):
    """The motion's gestures and one more (a misspelling, or another motion's): one line naming it, no output."""
    row = ", ".join(["5"] * 17)
    bad = tmp_path / "g.toml"
    bad.write_text(f"[gestures]\nbend = [{row}]\nstopped = [{row}]\nflap = [{row}]\n")
    out = tmp_path / "x.csv"
    assert main(["motion", "brake", "--gestures", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "brake has no gesture 'flap' (its gestures: bend, stopped, straight)" in err
    assert not out.exists()


def test_help_lists_every_command_with_a_whole_summary(capsys):
    """`fishmotion --help`: each command's one-line summary is a whole sentence, not cut at an abbreviation's
    period ("Fig.") or at click's 45 characters ("...")."""
    assert main(["--help"]) == 0
    listed = capsys.readouterr().out.split("Commands:")[1].strip().splitlines()
    assert {line.split()[0] for line in listed} == {"demo", "figure", "live", "motion", "scenarios", "species", "tank"}
    for line in listed:
        assert line.rstrip().endswith(".") and not line.rstrip().endswith("..."), line



def test_a_bare_command_shows_its_help(capsys):
    assert main([]) == 0
    assert "Commands:" in capsys.readouterr().out


def test_side_by_name_in_the_python_api():
    import fishmotion
    from fishmotion.errors import FishmotionError

    by_name = fishmotion.simulate_motion("c-turn", seconds=1, side="right").stack("heading_deg")
    by_sign = fishmotion.simulate_motion("c-turn", seconds=1, side=-1).stack("heading_deg")
    np.testing.assert_array_equal(by_name, by_sign)
    np.testing.assert_array_equal(by_name, fishmotion.simulate_motion("c-turn", seconds=1, side="Right")
                                  .stack("heading_deg"))  # as a user may type it
    assert by_name[-1] < -90  # a right turn: heading falls
    for bad in ("rigth", 2, 0):  # a side of 2 turned 240°, past the trout's 180°; 0 not at all
        with pytest.raises(FishmotionError, match=rf"side must be left or right \(or 1 or -1\), got '?{bad}'?"):
            fishmotion.simulate_motion("c-turn", side=bad)


def test_side_as_a_sign_on_the_command_line(tmp_path, capsys):
    """`--side -1` and `--side 1` (as the error message offers them) turn right and left like the names."""
    import pyarrow.csv as pacsv

    def last_heading(side):
        out = tmp_path / f"c{side}.csv"
        assert main(["motion", "c-turn", "--out", str(out), "--seconds", "1", "--side", side]) == 0
        return pacsv.read_csv(out)["heading_deg"].to_numpy()[-1]

    assert last_heading("-1") == last_heading("right") < -90
    assert last_heading("1") == last_heading("left") > 90
    assert main(["motion", "c-turn", "--out", str(tmp_path / "x.csv"), "--side", "-2"]) == 2
    assert "side must be left or right (or 1 or -1), got '-2'" in capsys.readouterr().err


def test_small_things_a_user_review_found(tmp_path, capsys):
    """A missing motion NAME lists the choices; a name that is all suffix (".csv", a hidden file) says so; an
    output that is a symbolic link is written through to its target; the tank's and the motion's --seed, --fish,
    --seconds and --fps errors read alike; a shipped scenario is named as typed; one fish has no gap to report."""
    from fishmotion.errors import FishmotionError
    from fishmotion.tank import load_scenario, summary, tank_simulation

    def one_line(args, *parts):
        assert main(args) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and all(p in err for p in parts), err

    one_line(["motion", "--out", str(tmp_path / "x.csv")], "give a motion NAME: one of cruise, burst, glide")
    one_line(["motion", "glide", "--out", str(tmp_path / ".csv")], "the name has no suffix to pick a format by")
    one_line(["motion", "glide", "--out", ""], "error: the output needs a file's name (its suffix picks the format)")
    (tmp_path / "real").mkdir()
    (tmp_path / "link.csv").symlink_to(tmp_path / "real" / "t.csv")
    assert main(["motion", "glide", "--seconds", "1", "--out", str(tmp_path / "link.csv")]) == 0
    assert (tmp_path / "link.csv").is_symlink() and (tmp_path / "real" / "t.csv").stat().st_size > 0
    capsys.readouterr()
    out = str(tmp_path / "t.csv")
    for cmd in (["motion", "glide"], ["tank", "paper-50"]):
        one_line([*cmd, "--seed", "-3", "--out", out], "--seed must be a whole number ≥ 0, got -3")
        one_line([*cmd, "--fps", "0", "--out", out], "--fps must be between 0.1 and 1000, got 0")
        one_line([*cmd, "--seconds", "inf", "--out", out], "--seconds must be a positive finite number, got inf")
    one_line(["tank", "paper-50", "--fish", "0", "--out", out], "--fish must be a whole number ≥ 1, got 0")
    one_line(["motion", "l-turn", "--angle", "30", "--out", out], "error: --angle for l-turn must be between 45")
    one_line(["motion", "cruise", "--side", "right", "--out", out],
             "error: --side applies to c-turn, l-turn and s-turn, not cruise")
    with pytest.raises(FishmotionError, match="^fish must be a whole number ≥ 1, got 0"):  # Python: no flag
        load_scenario("paper-50", fish=0)
    one_line(["tank", "paper-50", "--fish", "100000", "--out", out], "scenario paper-50: ")
    sim = tank_simulation(load_scenario("paper-50", fish=1, seconds=0.1))
    sim.run(0.1, 30)
    assert ", one fish: no gap between bodies" in summary(sim) and "no two bodies within" not in summary(sim)


def test_a_clip_that_ends_before_its_motion_says_so(tmp_path, capsys):
    """A note (CLI) or a FishmotionNote warning (Python) where the clip ends in the lead-in or in a stage that
    ends; none where the motion is done, held (the brake's rest) or cycling (the glide's burst and glide)."""
    import warnings

    import fishmotion
    from fishmotion.errors import FishmotionNote

    out = tmp_path / "m.csv"
    for args, note in ((["brake", "--seconds", "0.5"],
                        "at 0.5 s the brake has not begun (the fish still cruises in its lead-in)"),
                       (["brake", "--seconds", "1"], "at 1 s the brake is still in its stage 'bend'"),
                       (["c-turn", "--seconds", "0.4"], "at 0.4 s the c-turn is still in its stage 'recover'")):
        assert main(["motion", *args, "--out", str(out)]) == 0
        assert f"note: {note}: a longer run shows its end" in capsys.readouterr().err
    for args in (["brake", "--seconds", "3"], ["c-turn"], ["glide", "--seconds", "1.2"], ["cruise"]):
        assert main(["motion", *args, "--out", str(out)]) == 0
        assert "note:" not in capsys.readouterr().err, args
    with pytest.warns(FishmotionNote, match="at 1 s the s-turn is still in its stage 'tail'"):
        fishmotion.simulate_motion("s-turn", seconds=1)
    with warnings.catch_warnings():
        warnings.simplefilter("error", FishmotionNote)
        fishmotion.simulate_motion("s-turn", seconds=3)


def test_a_run_is_a_whole_number_of_frames_never_shorter_than_asked(tmp_path, capsys):
    """seconds × fps not whole: the run goes on to the next frame, and says so; whole: as asked, no note."""
    import pyarrow.csv as pacsv

    from fishmotion.simulation import frame_count, length_note

    assert frame_count(10, 30) == 301 and frame_count(10, 29.97) == 301  # 299.7 intervals → 300
    assert frame_count(1.4, 1) == 3 and frame_count(1, 0.5) == 2 and frame_count(0.01, 30) == 2
    assert length_note(10, 30) is None and length_note(2, 1 / 3) is not None
    assert length_note(1000.0004, 1000) is not None and length_note(50000.01, 30) is not None  # long runs too
    assert "simulating 10000.03333 s (300001 frame intervals)" in length_note(10000.01, 30)
    out = tmp_path / "g.csv"
    assert main(["motion", "glide", "--out", str(out), "--seconds", "1.4", "--fps", "1"]) == 0
    assert sorted(set(pacsv.read_csv(out)["time_s"].to_pylist())) == pytest.approx([0.0, 1.0, 2.0])
    assert "note: 1.4 s is not a whole number of frames at 1 fps; simulating 2 s (2 frame intervals)" in \
        capsys.readouterr().err
    assert main(["motion", "glide", "--out", str(out), "--seconds", "2", "--fps", "1"]) == 0
    assert "note:" not in capsys.readouterr().err


def test_an_output_in_a_file_not_a_folder_and_an_output_that_is_an_input(tmp_path, capsys):
    (tmp_path / "f").write_text("a file")
    assert main(["motion", "glide", "--out", str(tmp_path / "f" / "x.csv")]) == 2
    assert "'f' is a file, not a folder" in capsys.readouterr().err.replace(str(tmp_path) + "/", "")
    row = ", ".join(["5"] * 17)
    gestures = tmp_path / "g.csv"  # a gestures file (TOML) that happens to end in .csv
    gestures.write_text(f"[gestures]\nbend = [{row}]\nstopped = [{row}]\n")
    scenario = tmp_path / "s.csv"
    scenario.write_text((tmp_path / "g.csv").read_text().replace("[gestures]", "# not read"))
    before = {p.name: p.read_text() for p in tmp_path.iterdir() if p.is_file()}
    for argv in (["motion", "brake", "--gestures", str(gestures), "--out", str(gestures)],
                 ["tank", str(scenario), "--out", str(scenario)]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "it is the input file" in err, err
    assert {p.name: p.read_text() for p in tmp_path.iterdir() if p.is_file()} == before
    import fishmotion
    from fishmotion.errors import FishmotionError

    with pytest.raises(FishmotionError, match="it is the input file"):  # the Python API refuses it as well
        fishmotion.write_motion("brake", gestures, gestures=gestures)
    assert {p.name: p.read_text() for p in tmp_path.iterdir() if p.is_file()} == before


def test_a_motion_table_that_cannot_fit_is_refused(tmp_path, capsys, monkeypatch):
    import shutil

    usage = shutil.disk_usage(tmp_path)
    monkeypatch.setattr(shutil, "disk_usage", lambda path: usage._replace(free=10**9))  # 1 GB free
    out = tmp_path / "day.csv"  # a day at 100 fps: 8.6M frames of 17 rows, at least 6.82 GB of CSV
    assert main(["motion", "cruise", "--seconds", "86400", "--fps", "100", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "take at least 6.82 GB" in err and "has 1.00 GB free" in err, err
    assert list(tmp_path.iterdir()) == []


def test_errors_while_writing_name_the_output(tmp_path, capsys, monkeypatch):
    """A folder that refuses the temporary file (read-only; root ignores modes, so the refusal is simulated) and a
    disk that fills during the run: one line naming the file asked for, exit 2, nothing left."""
    import errno
    import tempfile

    from fishmotion.exporters.gltf import GlbWriter

    out = tmp_path / "clip.glb"

    def refused(*args, **kwargs):
        raise PermissionError(errno.EACCES, "Permission denied", str(tmp_path / ".clip.glb.x.part.glb"))

    with monkeypatch.context() as m:
        m.setattr(tempfile, "mkstemp", refused)
        assert main(["motion", "glide", "--out", str(out)]) == 2
    assert capsys.readouterr().err == f"fishmotion: error: cannot write {str(out)!r}: Permission denied\n"

    def full(self, frame):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(GlbWriter, "write", full)
    assert main(["motion", "glide", "--out", str(out)]) == 2
    assert capsys.readouterr().err == f"fishmotion: error: cannot write {str(out)!r}: No space left on device\n"
    assert list(tmp_path.iterdir()) == []

    def full_as_arrow_says(self, frame):  # pyarrow's OSError has no errno, only its text
        raise OSError("Error writing bytes to file. Detail: [errno 28] No space left on device")

    monkeypatch.setattr(GlbWriter, "write", full_as_arrow_says)
    assert main(["motion", "glide", "--out", str(out)]) == 2
    assert capsys.readouterr().err == f"fishmotion: error: cannot write {str(out)!r}: No space left on device\n"


def test_a_gif_above_50_fps_says_the_frames_it_holds(tmp_path, capsys):
    out = tmp_path / "fast.gif"
    assert main(["motion", "c-turn", "--seconds", "1", "--fps", "60", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    with Image.open(out) as im:
        frames = im.n_frames
    assert frames == 31  # 61 frames at 60 fps, one in 2 kept
    assert f"{frames} frames at 30 fps (one in 2 of the run's 61" in err, err


def test_write_motion_returns_a_short_description(tmp_path):
    import fishmotion

    info = fishmotion.write_motion("glide", tmp_path / "glide.parquet", seconds=10)
    assert repr(info) == "<RecordingInfo 'glide': 1 fish, 301 frames at 30 fps, dt 0.0047619 s>"  # not pages of arrays


def test_a_gestures_file_with_a_byte_order_mark_reads_as_without(tmp_path):
    import pyarrow.csv as pacsv

    bent = ", ".join(["-10"] * 15 + ["0", "0"])
    text = f"[gestures]\nbend = [{bent}]\nstopped = [{bent}]\n"
    (tmp_path / "plain.toml").write_text(text)
    (tmp_path / "marked.toml").write_bytes(b"\xef\xbb\xbf" + text.encode())  # as some Windows editors save UTF-8
    tables = []
    for name in ("plain", "marked"):
        out = tmp_path / f"{name}.csv"
        assert main(["motion", "brake", "--gestures", str(tmp_path / f"{name}.toml"), "--out", str(out)]) == 0
        tables.append(pacsv.read_csv(out))
    assert tables[0].equals(tables[1])


def test_a_second_sigterm_does_not_cut_the_clean_up_short(tmp_path):
    """`kill` twice in quick succession (as impatient users and some supervisors do): the first starts the clean-up,
    the second is ignored, so the run still exits 130 with no file and no temporary file (a 1.1 GB .part file was
    left when the second one interrupted the first's clean-up)."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "hour.parquet"  # an hour at 100 fps: minutes of writing, ~90 MB at most
    run = subprocess.Popen([sys.executable, "-m", "fishmotion.cli", "motion", "cruise", "--seconds", "3600",
                            "--fps", "100", "--out", str(out)], stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not any(p.name.endswith(".part.parquet") for p in tmp_path.iterdir()):  # writing has begun
            assert run.poll() is None and time.monotonic() < deadline, run.stderr.read() if run.poll() else "no file"
            time.sleep(0.05)
        time.sleep(1.0)
        run.send_signal(signal.SIGTERM)
        time.sleep(0.02)
        run.send_signal(signal.SIGTERM)
        assert run.wait(timeout=60) == 130
    finally:
        if run.poll() is None:  # a failed assertion must not leave it writing
            run.kill()
            run.wait()
    assert run.stderr.read().strip().splitlines()[-1] == "fishmotion: interrupted"
    assert list(tmp_path.iterdir()) == []


def _read(path):
    """The table at path (.parquet or .csv) as {column: array}, read by pyarrow."""
    import pyarrow.csv as pacsv

    table = pq.read_table(path) if path.suffix == ".parquet" else pacsv.read_csv(path)
    return {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}


def test_the_readme_defaults_hold_when_no_parameter_is_given(tmp_path):
    """README: 3 s at 30 fps of a rainbow trout; a C-turn of 120° and an L-turn of 90°, to the left; an S-turn
    offset and a climb or dive of one body length."""
    L = get_species("rainbow-trout").length_m
    last = {}
    for motion in ("c-turn", "l-turn", "s-turn", "ascend", "descend"):
        out = tmp_path / f"{motion}.parquet"
        assert main(["motion", motion, "--out", str(out)]) == 0
        t = _read(out)
        assert len(t["time_s"]) == 91 * 17 and t["time_s"].max() == pytest.approx(3.0)
        assert set(t["species"]) == {"rainbow-trout"}
        last[motion] = {k: v[-17] for k, v in t.items()}  # the head tip (point 0) of the last frame
        # the head tip swings about the path with the wave (README): its mean over the last half second
        last[motion]["mean"] = {a: t[a][t["point"] == 0][-15:].mean() for a in ("y_m", "z_m")}
    assert last["c-turn"]["heading_deg"] == pytest.approx(120.0, abs=0.5)
    assert last["l-turn"]["heading_deg"] == pytest.approx(90.0, abs=0.5)
    assert last["s-turn"]["heading_deg"] == pytest.approx(0.0, abs=0.5)
    assert last["s-turn"]["mean"]["z_m"] == pytest.approx(-L, abs=0.01 * L)  # to the left: toward −Z_w
    assert last["ascend"]["mean"]["y_m"] == pytest.approx(L, abs=0.01 * L)
    assert last["descend"]["mean"]["y_m"] == pytest.approx(-L, abs=0.01 * L)


def test_pitch_and_wave_intensity_columns_carry_the_motion(tmp_path):
    """A climb pitches nose up on the way and ends level (pitch_deg); a glide writes I = 0 while it glides and
    the normal wave, 1, when it beats again (wave_intensity)."""
    up, glide = tmp_path / "up.csv", tmp_path / "glide.csv"
    assert main(["motion", "ascend", "--out", str(up), "--seconds", "4"]) == 0
    assert main(["motion", "glide", "--out", str(glide), "--seconds", "4"]) == 0
    pitch = _read(up)["pitch_deg"]
    assert pitch.max() > 10 and abs(pitch[-1]) < 0.5 and pitch.min() > -0.5
    intensity = _read(glide)["wave_intensity"]
    assert (intensity == 0).mean() > 0.1 and np.isclose(intensity, 1.0).any()
    assert intensity.max() <= 1.0 + 1e-12  # a glide never bursts


def test_seed_sets_where_in_its_tail_beat_the_fish_starts(tmp_path):
    tables = {}
    for name, seed in (("a", 0), ("b", 0), ("c", 1)):
        out = tmp_path / f"{name}.parquet"
        assert main(["motion", "cruise", "--out", str(out), "--seconds", "1", "--seed", str(seed)]) == 0
        tables[name] = _read(out)
    def xyz(t):
        return np.stack([t["x_m"], t["y_m"], t["z_m"]], axis=1)
    np.testing.assert_array_equal(xyz(tables["a"]), xyz(tables["b"]))
    sway = np.abs(xyz(tables["a"]) - xyz(tables["c"])).max()
    assert sway > 0.05 * get_species("rainbow-trout").length_m  # another phase: the tail elsewhere


def test_a_figure_of_another_species_draws_that_species(tmp_path, capsys):
    trout, eel = tmp_path / "trout.png", tmp_path / "eel.png"
    assert main(["figure", "envelope", "--out", str(trout)]) == 0
    assert main(["figure", "envelope", "--species", "european-eel", "--out", str(eel)]) == 0
    assert main(["figure", "envelope", "--species", "shark", "--out", str(tmp_path / "x.png")]) == 2
    assert "unknown species 'shark'" in capsys.readouterr().err
    with Image.open(trout) as a, Image.open(eel) as b:
        assert a.size == b.size and not np.array_equal(np.asarray(a), np.asarray(b))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["eel.png", "trout.png"]
