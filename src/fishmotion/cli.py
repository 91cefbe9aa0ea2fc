"""The ``fishmotion`` command line. Bad input: one line on stderr, exit status 2, nothing written."""

from __future__ import annotations

import sys
import threading
import warnings
from contextlib import contextmanager
from pathlib import Path

import click

from .errors import FishmotionError, FishmotionNote, as_flags
from .motions import MOTION_NAMES

SIZE_HELP = ("Picture size of a video or sheet (.mp4, .gif, .png), WIDTHxHEIGHT  [default: .mp4 1280x720, .gif "
             "480x270, .png 1600x900 for a motion, 1920x720 for a tank]")
CAMERA_HELP = "Camera of a video (.mp4, .gif): front, top, follow[:K] or orbit  [default: front]"
SCENARIO_HELP = "The same as SCENARIO: a shipped scenario or a TOML file.  [default: paper-fig13]"
OUTPUT_HELP = "Output file; its suffix picks the format (.csv, .parquet, .glb, .usda, .usdc, .usd, .mp4, .gif, .png)."


def _frames_written(out, n_frames: int, fps: float, tank: bool = False) -> str:
    """What the file out holds of a run of n_frames at fps (of a tank, or of a motion): its writer's own words
    where it has them (a GIF keeps every k-th frame above 50 fps; a sheet five snapshots of a motion, or five
    front views and a top view of a tank), else "N frames at F fps"."""
    from .exporters import exporter_class

    written = getattr(exporter_class(out), "written", None)
    return written(n_frames, fps, tank) if written is not None else f"{n_frames} frames at {fps:g} fps"


@contextmanager
def _notes():
    """The run inside may raise FishmotionNote warnings (a run longer than asked, a clip that ends before its
    motion): each printed after it as a "note:" line; any other warning passed on as it came."""
    caught = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", FishmotionNote)
            yield
    finally:  # a run that failed too says what it noted, before its error
        for w in caught:
            if issubclass(w.category, FishmotionNote):
                click.echo(f"note: {w.message}", err=True)
            else:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)


@contextmanager
def progress_bar(label: str, unit: str = "frames"):
    """A rich progress bar on stderr (only on a terminal); yields a ``progress(done, total)`` callback, called
    after every frame (or other unit of work), which also ends the run should a SIGTERM's KeyboardInterrupt have
    been lost."""
    if not sys.stderr.isatty():
        yield lambda done, total: _check_terminated()
        return
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    with Progress(TextColumn("{task.description}"), BarColumn(), TimeRemainingColumn(), console=Console(stderr=True),
                  transient=True) as bar:
        task = bar.add_task(label, total=None)  # a pulsing bar until the first count
        yield lambda done, total: (_check_terminated(), bar.update(task, completed=done, total=total,
                                                                   description=f"{label} {done}/{total} {unit}"))


class _Interrupted(Exception):
    """A Ctrl-C or SIGTERM inside a command, carried past click (which prints a blank line for it)."""


class _Group(click.Group):
    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt as exc:
            raise _Interrupted from exc


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="fishmotion")
def cli():
    """Fish that burst, glide, brake and turn as real fish do (Ueng & Chen 2014)."""


@cli.command()
@click.argument("name", metavar="NAME", required=False)  # required: checked in the body, with the names
@click.option("--out", "out", required=True, help=OUTPUT_HELP)
@click.option("--species", default="rainbow-trout", show_default=True, help="Species (see `fishmotion species`).")
@click.option("--seconds", default=3.0, show_default=True, type=float, help="Length of the clip.")
@click.option("--fps", default=30.0, show_default=True, type=float, help="Frames recorded per second.")
@click.option("--angle", type=float, default=None,
              help="Turning angle, degrees: c-turn 1 to the species' limit (default 120), l-turn 45–120 (default 90).")
@click.option("--side", type=str, default=None,
              help="left or right, or 1 or -1 (c-turn, l-turn, s-turn; default left).")
@click.option("--offset", type=float, default=None,
              help="Sideways offset of an s-turn, metres (default: a body length).")
@click.option("--height", type=float, default=None,
              help="Height climbed or dived, metres: ascend/descend (default: a body length); a c-, l- or "
                   "s-turn climbs it as it turns, dives below 0 (default: level; at most a body length).")
@click.option("--gestures", type=str, default=None, help="TOML file replacing the motion's key frames.")
@click.option("--seed", default=0, show_default=True, type=int, help="Random seed (initial tail-beat phase).")
@click.option("--size", default=None, help=SIZE_HELP)
@click.option("--camera", default=None, help=CAMERA_HELP)
def motion(name, out, species, seconds, fps, angle, side, offset, height, gestures, seed, size, camera):
    """Simulate one fish performing motion NAME and write it to --out.

    NAME is one of: cruise burst glide brake c-turn l-turn s-turn ascend descend.
    The fish starts at the origin heading +X, upright, cruising.
    """
    from .api import side_sign, write_motion

    if name is None:
        raise FishmotionError(f"give a motion NAME: one of {', '.join(MOTION_NAMES)}")
    if name not in MOTION_NAMES:
        raise FishmotionError(f"unknown motion {name!r}; choose one of: {', '.join(MOTION_NAMES)}")
    params = {} if side is None else {"side": side_sign(side)}
    picture = _picture(out, size, camera)  # bad picture options before the run
    for key, value in (("angle", angle), ("offset", offset), ("height", height)):
        if value is not None:
            params[key] = value
    with _notes():
        with progress_bar(f"{name}") as progress, _writing(out):
            info = write_motion(name, out, seconds=seconds, fps=fps, species=species, seed=seed,
                                gestures=gestures, progress=progress, writer_options=picture, **params)
        click.echo(f"wrote {out}: {name} ({species}), {_frames_written(out, info.n_frames, fps)}", err=True)


@cli.command("species")
def species_cmd():
    """List the shipped species and their key parameters."""
    from .species import get_species, species_names

    click.echo(f"{'name':16} {'length':>8} {'λ':>8} {'v':>9} {'u/v':>5} {'cruise':>9} {'beat':>7} {'b':>5}  build")
    for name in species_names():
        s = get_species(name)
        click.echo(
            f"{s.name:16} {s.length_m * 1000:6.1f}mm {s.wavelength_m * 1000:6.2f}mm {s.wave_speed_mps:6.3f}m/s "
            f"{s.speed_ratio:5.2f} {s.cruise_speed_mps:6.3f}m/s {s.tail_beat_hz:5.2f}Hz {s.glide_drag:5.2f}  {s.build}"
        )


@cli.command("scenarios", short_help="List the shipped tank scenarios.")
def scenarios_cmd():
    """List the shipped tank scenarios: fish, tank size, obstacles, simulated seconds."""
    from .tank.scenario import read_scenario_file, scenario_names

    names = scenario_names()
    wide = max(map(len, names + ("name",)))
    click.echo(f"{'name':{wide}} {'fish':>7} {'tank (m)':>14} {'obstacles':>9} {'seconds':>7}  description")
    for name in names:
        _, m = read_scenario_file(name)
        size = " × ".join(f"{v:g}" for v in m.tank.size)
        click.echo(f"{name:{wide}} {sum(g.count for g in m.fish):>7,} {size:>14} {len(m.obstacles):>9} "
                   f"{m.run.seconds:>7g}  {m.description}")


@cli.command(short_help="Draw a figure: envelope, controllable-wave, speed, trajectories.")
@click.argument("name")
@click.option("--out", "out", required=True, help="PNG file to write.")
@click.option("--species", default="rainbow-trout", show_default=True, help="Species (see `fishmotion species`).")
def figure(name, out, species):
    """Draw figure NAME: envelope, controllable-wave, speed or trajectories (PNG)."""
    from .figures import FIGURES, draw_figure

    if name not in FIGURES:
        raise FishmotionError(f"unknown figure {name!r}; choose one of: {', '.join(FIGURES)}")
    with _writing(out):
        draw_figure(name, out, species=species)
    click.echo(f"wrote {out}", err=True)


@cli.command(short_help="The paper's tank (100 fish, 11 obstacles) rendered to a video.")
@click.argument("scenario_arg", metavar="[SCENARIO]", required=False)
@click.option("--out", "out", default="fishmotion-demo.mp4", show_default=True,
              help="Video (.mp4, .gif) or snapshot sheet (.png).")
@click.option("--scenario", default=None, help=SCENARIO_HELP)
@click.option("--fish", default=None, type=int, help="Number of fish (default: the scenario's; paper-fig13: 100).")
@click.option("--seconds", default=None, type=float,
              help="Length of the video (default: the scenario's run.seconds; paper-fig13: 20).")
@click.option("--fps", default=None, type=float,
              help="Frames per second (default: the scenario's run.fps; paper-fig13: 30).")
@click.option("--size", default="1280x720", show_default=True, help="Picture size, WIDTHxHEIGHT pixels.")
@click.option("--camera", default=None, help="front, top, follow[:K] or orbit (a video's; default front).")
@click.option("--seed", default=None, type=int, help="Random seed (default: the scenario's).")
@click.option("--still", default=None, help="Also save the mid-run frame as this PNG.")
def demo(scenario_arg, out, scenario, fish, seconds, fps, size, camera, seed, still):
    """The paper's tank (Fig. 13: 100 fish, 11 obstacles) rendered to a video; prints a cost profile.

    SCENARIO (or --scenario): a shipped scenario (see `fishmotion scenarios`) or a TOML file; paper-fig13 if none.
    """
    from .exporters import not_an_input
    from .render.camera import parse_camera
    from .render.demo import cost_profile, run_demo
    from .simulation import frame_count
    from .tank import violations_line

    if camera is not None and not out.lower().endswith(".png"):  # (a sheet refuses any camera: `run_demo`)
        parse_camera(camera)  # before the scenario is loaded and the renderer started
    scenario = _one_scenario(scenario_arg, scenario)
    not_an_input(out, scenario)
    not_an_input(still, scenario)
    with _notes():
        with progress_bar("demo") as progress, _writing(out):
            sim, writer, wall, sc = run_demo(out, scenario=scenario, fish=fish, seconds=seconds, fps=fps,
                                             size=_parse_size(size), camera=camera, seed=seed, still=still,
                                             progress=progress)
        fps = sc.fps
        n_frames = frame_count(sim.state.time, fps)
        # on stderr, as tank and motion report (stdout stays free for a pipe)
        click.echo(f"wrote {out}: {sim.state.n} fish ({Path(scenario).name.removesuffix('.toml')}), "
                   f"{sim.state.time:.1f} s, {_frames_written(out, n_frames, fps, tank=True)}, made in {wall:.1f} s "
                   f"({wall / max(sim.state.time, 1e-9):.2f} s per simulated second)", err=True)
    if still:
        click.echo(f"wrote {still}", err=True)
    click.echo(violations_line(sim.guard), err=True)
    click.echo("cost profile (as the paper's Table 3, share of the work):", err=True)
    for name, spent, percent in cost_profile(sim.timings, getattr(writer, "timings", None), wall):
        click.echo(f"  {name:28} {spent:7.2f} s {percent:5.1f} %", err=True)


@cli.command()
@click.argument("scenario_arg", metavar="[SCENARIO]", required=False)
@click.option("--scenario", default=None, help=SCENARIO_HELP)
@click.option("--fish", default=None, type=int, help="Number of fish (default: the scenario's).")
@click.option("--size", default="1280x720", show_default=True, help="Window size, WIDTHxHEIGHT pixels.")
@click.option("--seed", default=None, type=int, help="Random seed (default: the scenario's).")
@click.option("--frames", default=None, type=int, help="Close after this many frames (for tests and timing).")
@click.option("--screenshot", default=None, help="Save the last frame shown as this PNG on closing.")
def live(scenario_arg, scenario, fish, size, seed, frames, screenshot):
    """A window that simulates SCENARIO and renders it as it runs.

    Drag to orbit, scroll to zoom, space to pause, +/- to change the simulation speed, C to cycle cameras,
    Esc to quit. The overlay shows fps, fish count and the motions in progress.
    """
    from .render.live import run_live

    shown = run_live(_one_scenario(scenario_arg, scenario), fish=fish, size=_parse_size(size), seed=seed,
                     frames=frames, screenshot=screenshot)
    click.echo(f"showed {shown} frames" + (f"; wrote {screenshot}" if screenshot else ""), err=True)


def _one_scenario(given, option) -> str:
    """The scenario a command runs: SCENARIO or --scenario (both only where they agree), paper-fig13 if neither."""
    if given is not None and option is not None and given != option:
        raise FishmotionError(f"two scenarios given: {given!r} and --scenario {option!r}")
    return given if given is not None else option if option is not None else "paper-fig13"


def _picture(out, size, camera) -> dict:
    """The writer options of --size and --camera (a video takes both, a sheet of snapshots its size); refused for
    any other output."""
    from .exporters import PICTURE_SUFFIXES, VIDEO_SUFFIXES, exporter_class
    from .render.camera import parse_camera

    exporter_class(out)  # an unknown suffix first, as without these options
    suffix = Path(out).suffix.lower()
    if (size is not None or camera is not None) and suffix not in PICTURE_SUFFIXES:
        given = "--size" if camera is None else "--camera" if size is None else "--size and --camera"
        takes = (f"a video or a sheet of snapshots ({', '.join(PICTURE_SUFFIXES)})" if camera is None else
                 f"a video ({', '.join(VIDEO_SUFFIXES)})")  # a sheet has its own views
        raise FishmotionError(f"{given}: for {takes}, not {suffix or 'a file without a suffix'}")
    options = {}
    if size is not None:
        options["size"] = _parse_size(size)
    if camera is not None:
        if suffix not in VIDEO_SUFFIXES:
            raise FishmotionError("--camera: a sheet of snapshots (.png) has its own views; leave it out")
        parse_camera(camera)
        options["camera"] = camera
    return options


def _parse_size(text: str) -> tuple[int, int]:
    """(width, height) from "1280x720"."""
    import re

    match = re.fullmatch(r"([0-9]+)x([0-9]+)", str(text).lower())  # not str.isdigit, which takes "²"
    if match is None:
        raise FishmotionError(f"--size must look like 1280x720, got {text!r}")
    return int(match[1]), int(match[2])


@contextmanager
def _writing(out):
    """An OSError while writing out (a full disk, a folder made read-only) becomes one line naming out."""
    from .errors import write_error

    try:
        yield
    except OSError as exc:
        raise write_error(out, exc) from None


@cli.command(short_help="Simulate a tank of autonomous fish; write their kinematics.")
@click.argument("scenario_arg", metavar="[SCENARIO]", required=False)
@click.option("--scenario", default=None, help=SCENARIO_HELP)
@click.option("--out", "out", required=True, help=OUTPUT_HELP)
@click.option("--fish", default=None, type=int, help="Number of fish (default: the scenario's).")
@click.option("--seconds", default=None, type=float, help="Simulated seconds (default: the scenario's).")
@click.option("--fps", default=None, type=float, help="Frames recorded per second (default: the scenario's).")
@click.option("--seed", default=None, type=int, help="Random seed (default: the scenario's).")
@click.option("--size", default=None, help=SIZE_HELP)
@click.option("--camera", default=None, help=CAMERA_HELP)
def tank(scenario_arg, scenario, out, fish, seconds, fps, seed, size, camera):
    """Simulate a tank of autonomous fish (SCENARIO: a shipped name or a TOML file) and write it to --out.

    Prints a summary to stderr: violations of the guarantees, motions chosen, smallest clearances, steps/s.
    """
    import time

    from .exporters import VIDEO_SUFFIXES, check_disk_room, exporter_for, not_an_input
    from .simulation import frame_count
    from .tank import load_scenario, summary, tank_simulation

    scenario = _one_scenario(scenario_arg, scenario)

    not_an_input(out, scenario)
    options = _picture(out, size, camera)
    if Path(out).suffix.lower() in VIDEO_SUFFIXES:  # drawn and encoded in a process of its own, as the demo's
        options["background"] = True
    sink = exporter_for(out, **options)  # a bad --out is refused before placement
    with _notes():  # (placement too notes: fish placed away from their heights)
        with progress_bar("placing", "fish") as placed:
            sc = load_scenario(scenario, fish=fish, seconds=seconds, seed=seed, fps=fps, progress=placed)
        check_disk_room(sink, out, sc.n_fish, frame_count(sc.seconds, sc.fps))
        sim = tank_simulation(sc)
        t0 = time.perf_counter()
        with progress_bar(f"tank {sc.name}") as progress, _writing(out):
            info = sim.run(sc.seconds, sc.fps, [sink], progress=progress, title=f"tank {sc.name}")
        written = _frames_written(out, info.n_frames, sc.fps, tank=True)
        click.echo(f"wrote {out}: {sc.n_fish} fish ({sc.name}), {written}", err=True)
    click.echo(summary(sim, time.perf_counter() - t0), err=True)


_terminated = False  # a SIGTERM came


def _interrupt(signum, frame):
    import signal

    global _terminated
    _terminated = True
    signal.signal(signal.SIGTERM, signal.SIG_IGN)  # a second one (`kill` twice) must not cut the clean-up short
    raise KeyboardInterrupt  # SIGTERM cleans up like Ctrl-C: sinks discard their temporary files


def _check_terminated():
    """Raise the KeyboardInterrupt of a SIGTERM again where it was lost: raised while numba was compiling (inside
    one of LLVM's callbacks into Python) it is printed and dropped, or comes back wrapped in another error."""
    if _terminated:
        raise KeyboardInterrupt


def main(argv=None) -> int:
    """Entry point: runs the CLI and turns every bad input into one line and exit status 2."""
    import signal

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _interrupt)
    if not (sys.argv[1:] if argv is None else argv):  # a bare `fishmotion`: its help, not a usage error
        argv = ["--help"]
    try:
        try:
            with as_flags():  # errors name parameters as flags (--seconds), not as Python's arguments
                cli.main(args=argv, prog_name="fishmotion", standalone_mode=False)
        except Exception:
            _check_terminated()  # an error that a SIGTERM caused is an interruption
            raise
    except FishmotionError as exc:
        click.echo(f"fishmotion: error: {exc}", err=True)
        return 2
    except (click.exceptions.Abort, KeyboardInterrupt, _Interrupted):
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, signal.SIG_IGN)  # the clean-up is done: a second one must not undo the exit
        click.echo("fishmotion: interrupted", err=True)
        return 130
    except click.ClickException as exc:  # usage errors: one line, not a usage dump
        click.echo(f"fishmotion: error: {exc.format_message()}", err=True)
        return 2
    except OSError as exc:
        click.echo(f"fishmotion: error: {exc}", err=True)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())


def console() -> None:
    """Console-script wrapper: exit with main()'s status."""
    sys.exit(main())
