"""The Python API refuses bad input in one line (FishmotionError) as the command line does, and takes what
notebook code passes it (NumPy's numbers)."""

import math

import numpy as np
import pytest

import fishmotion
from fishmotion import (
    FishmotionError,
    FishState,
    Recording,
    Simulation,
    SpeciesTable,
    default_library,
    get_species,
    heading_rotation,
    start_motion,
)
from fishmotion.api import motion_setup


def test_numpy_numbers_are_numbers_and_bools_are_not():
    """np.int64 and np.float32 (from np.arange, rng.integers) run as ints and floats do; True is refused."""
    rec = fishmotion.simulate_motion("glide", seconds=np.int64(1), fps=np.float32(30), seed=np.int64(3),
                                     angle=None)
    plain = fishmotion.simulate_motion("glide", seconds=1, fps=30, seed=3)
    np.testing.assert_array_equal(rec.stack("points"), plain.stack("points"))
    turned = fishmotion.simulate_motion("c-turn", seconds=1, angle=np.int64(90)).stack("heading_deg")
    np.testing.assert_array_equal(turned, fishmotion.simulate_motion("c-turn", seconds=1, angle=90.0)
                                  .stack("heading_deg"))
    for kw, message in ((dict(seconds=True), "seconds must be a positive finite number, got True"),
                        (dict(seed=np.True_), "seed must be a whole number ≥ 0"),
                        (dict(seed=1.5), "seed must be a whole number ≥ 0, got 1.5")):
        with pytest.raises(FishmotionError, match=f"^{message}"):  # a Python argument's name, not the flag's
            fishmotion.simulate_motion("glide", **kw)


@pytest.mark.parametrize("kw, message", [
    (dict(angel=90), "unknown motion parameter 'angel'; a motion takes side, angle, offset, height"),
    (dict(size=(64, 64)), "unknown motion parameter 'size'"),
    (dict(angle="90"), "angle must be a number, got '90'"),
    (dict(offset="abc"), "offset must be a number, got 'abc'"),
    (dict(height=[0.1]), r"height must be a number, got \[0.1\]"),
    (dict(side=[1, -1]), r"side of one fish must be one value, got \[1, -1\]"),
    (dict(side=True), "side must be left or right"),
    (dict(gestures=5), "gestures must be a TOML file's path, got 5"),
    (dict(angle=400), "^angle for c-turn must be between 1 and"),  # a Python argument's name, not --angle
    (dict(name="cruise", side="right"), "^side applies to c-turn, l-turn and s-turn, not cruise"),
])
def test_a_bad_motion_parameter_is_one_line(kw, message):
    name = kw.pop("name", "s-turn" if "offset" in kw else "ascend" if "height" in kw else "c-turn")
    with pytest.raises(FishmotionError, match=message):
        fishmotion.simulate_motion(name, seconds=1, **kw)


def test_a_bad_output_is_one_line(tmp_path):
    with pytest.raises(FishmotionError, match="the output must be a file's path .*, got None"):
        fishmotion.write_motion("glide", None)
    with pytest.raises(FishmotionError, match="it is a directory"):
        fishmotion.write_motion("glide", tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_run_and_step_check_their_arguments():
    sim = motion_setup("glide")
    for args, message in (((1, 0), "fps must be between 0.1 and 1000, got 0"),
                          (("1", 30), "seconds must be a positive finite number, got '1'"),
                          ((math.nan, 30), "seconds must be a positive finite number, got nan"),
                          ((-1, 30), "seconds must be a positive finite number, got -1")):
        with pytest.raises(FishmotionError, match=f"^{message}"):
            sim.run(*args, [])
    for dt in (0.05, 0.0, -0.01, math.nan):
        with pytest.raises(FishmotionError, match=r"dt must be above 0 and at most 0.005 s"):
            sim.step(dt)
    assert sim.steps == 0 and sim.state.time == 0.0  # nothing stepped
    sim.step(1 / 200)
    assert sim.steps == 1


def test_the_state_is_checked_where_it_is_made():
    """A field with another number of rows than position, a species index past the table, a selection of the
    wrong length: one line each, not a kernel reading past an array's end."""
    table, lib = SpeciesTable.of((get_species("rainbow-trout"),)), default_library()

    def state(n, **kw):
        return FishState(species=kw.pop("species", np.zeros(n, np.int64)), position=np.zeros((n, 3)),
                         rotation=heading_rotation(np.zeros(n)), speed=np.full(n, 0.2), **kw)

    with pytest.raises(FishmotionError, match=r"FishState.species must have shape \(3,\) .*got \(2,\)"):
        state(3, species=np.zeros(2, np.int64))
    with pytest.raises(FishmotionError, match=r"FishState.path_arc must have shape \(2, 65\)"):
        state(2, path_arc=np.zeros((2, 64)))
    with pytest.raises(FishmotionError, match="must index the species table's 1 species .*got 5 to 5"):
        Simulation(table, lib, state(1, species=np.array([5])))
    with pytest.raises(FishmotionError, match=r"which must be 2 booleans, one a fish, got shape \(3,\)"):
        start_motion(lib, table, state(2), np.ones(3, bool), lib.id("glide"))
    assert state(2).take([1]).n == 1  # a take is a state of its own rows


def test_a_recording_in_a_notebook():
    """len is its frames, its repr one line, a second run into it replaces the first's frames, and a name that
    is no frame field says which there are, and the table's names for fields (speed_mps, time_s, wave_intensity)
    are taken."""
    rec = Recording()
    assert repr(rec) == "<Recording: empty>"
    with pytest.raises(FishmotionError, match="the recording has no frames"):
        rec.stack("speed")
    sim = motion_setup("glide")
    sim.run(0.5, 30, [rec])
    sim.run(0.5, 30, [rec])
    assert len(rec) == 16 == rec.info.n_frames
    assert repr(rec) == "<Recording: 16 frames of 1 fish at 30 fps>"
    with pytest.raises(FishmotionError, match="a frame has no 'speed_m'; it has index, time, position"):
        rec.stack("speed_m")
    for column, field in (("speed_mps", "speed"), ("time_s", "time"), ("wave_intensity", "intensity")):
        np.testing.assert_array_equal(rec.stack(column), rec.stack(field))
    assert rec.motion_name(int(rec.frames[-1].motion[0])) == "glide"


def test_tank_entry_points_take_a_name_and_refuse_a_single_motion():
    from fishmotion.tank import summary, tank_simulation

    sim = tank_simulation("paper-50")
    assert sim.state.n == 50
    sim.run(0.1, 30, [Recording()])
    last = summary(sim).splitlines()[-1]  # the time per stage, a sink's as what it wrote
    assert last.startswith("time per stage: ") and "writing recording" in last and "output:" not in last
    with pytest.raises(FishmotionError, match="summary reports on a tank's simulation"):
        summary(motion_setup("glide"))


def test_a_run_longer_than_asked_warns_in_python_and_notes_on_the_command_line(tmp_path, capsys, monkeypatch):
    """seconds × fps not whole: a FishmotionNote from Simulation.run; the command prints it as a note, and passes
    any other warning on."""
    import warnings

    from fishmotion import api
    from fishmotion.cli import main
    from fishmotion.errors import FishmotionNote

    with pytest.warns(FishmotionNote, match=r"1.4 s is not a whole number of frames at 1 fps; simulating 2 s"):
        fishmotion.simulate_motion("glide", seconds=1.4, fps=1)
    with warnings.catch_warnings():
        warnings.simplefilter("error", FishmotionNote)
        fishmotion.simulate_motion("glide", seconds=2, fps=1)

    def warns_too(*args, **kw):
        warnings.warn("something else", RuntimeWarning, stacklevel=2)
        return write(*args, **kw)

    write = api.write_motion
    monkeypatch.setattr(api, "write_motion", warns_too)
    with pytest.warns(RuntimeWarning, match="something else"):
        assert main(["motion", "glide", "--seconds", "1.4", "--fps", "1", "--out", str(tmp_path / "g.csv")]) == 0
    err = capsys.readouterr().err
    assert "note: 1.4 s is not a whole number of frames at 1 fps; simulating 2 s (2 frame intervals)" in err
    assert "something else" not in err  # (passed on as a warning, not printed as a note)


def test_a_writer_refuses_options_it_does_not_take_and_a_second_run(tmp_path):
    """An option the suffix's writer does not take is one line naming both, before any run; a writer that has
    written its file refuses to start another (each run its own writer)."""
    from fishmotion.exporters import exporter_for

    for name, options, message in (("a.csv", dict(size=(64, 64)), r"a .csv writer \(CsvWriter\) takes no option"),
                                   ("a.glb", dict(fps=3), r"a .glb writer \(GlbWriter\) takes no option 'fps'"),
                                   ("a.mp4", dict(bogus=1), "takes no option 'bogus'; it takes crf, preset, size"),
                                   ("a.mp4", dict(crf="abc"), r"crf must be a whole number from 0 to 51 \(libx264's\)"),
                                   ("a.mp4", dict(crf=True), "crf must be a whole number from 0 to 51"),
                                   ("a.mp4", dict(preset="quick"), "preset must be one of libx264's: ultrafast, "),
                                   ("a.png", dict(sample=4), "takes no option 'sample'; it takes samples, size")):
        with pytest.raises(FishmotionError, match=message):
            exporter_for(tmp_path / name, **options)
    names = ["t.csv", "t.parquet", "t.glb", "t.png", "t.mp4"]
    for name in names:  # every kind of writer, the video's child process too
        writer = exporter_for(tmp_path / name, **({"size": (160, 90), "background": True} if name == "t.mp4" else {}))
        sim = motion_setup("glide")
        sim.run(0.5, 10, [writer])
        with pytest.raises(FishmotionError, match="again with the writer that wrote it: make a new one"):
            sim.run(0.5, 10, [writer])
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(names)


def test_a_run_that_fails_still_prints_its_notes(tmp_path, capsys, monkeypatch):
    """A note raised before a run's error is printed too, before the error's one line."""
    import warnings

    from fishmotion import api
    from fishmotion.cli import main
    from fishmotion.errors import FishmotionNote

    def noted_then_failed(*args, **kw):
        warnings.warn("a note first", FishmotionNote, stacklevel=2)
        raise FishmotionError("then the error")

    monkeypatch.setattr(api, "write_motion", noted_then_failed)
    assert main(["motion", "glide", "--out", str(tmp_path / "g.csv")]) == 2
    assert capsys.readouterr().err == "note: a note first\nfishmotion: error: then the error\n"


def test_frames_fall_at_whole_multiples_of_the_frame_interval():
    """Frame k is at k / fps exactly, not the sum of its steps (630 steps of 1/210 s sum to 2.9999999999999907 s),
    and a second run goes on from where the first ended."""
    rec = fishmotion.simulate_motion("glide", seconds=3, fps=30)
    np.testing.assert_array_equal(rec.stack("time"), np.arange(91) / 30)
    sim = motion_setup("glide")
    sim.run(1, 30, [])
    again = fishmotion.Recording()
    sim.run(1, 30, [again])
    np.testing.assert_array_equal(again.stack("time"), 1 + np.arange(31) / 30)


def test_objects_holding_arrays_print_and_compare_plainly():
    """A Scenario prints in a line; a Recording, a Frame or a World compared with == is itself and only itself
    (the dataclasses' field-by-field == asked NumPy for the truth of an array and raised)."""
    from fishmotion.tank import load_scenario

    sc = load_scenario("paper-50", fish=3)
    assert repr(sc) == ("<Scenario 'paper-50': 3 rainbow-trout in a 2.5 × 1 × 1.2 m tank with 10 obstacles; "
                        "20 s at 30 fps, seed 2>")
    a, b = (fishmotion.simulate_motion("glide", seconds=1) for _ in range(2))
    assert a == a and a != b and a.frames[0] == a.frames[0] and a.frames[0] != b.frames[0]
    assert sc.world == sc.world and sc.world != load_scenario("paper-50", fish=3).world
