"""The motion sheet picks its five snapshots from the manoeuvre itself, as the paper's Figs. 10–12 do."""

import numpy as np
import pytest

from fishmotion.api import motion_setup
from fishmotion.exporters.sheet import SheetWriter


class Keep(SheetWriter):
    """The sheet's frame choice without rendering it."""

    def close(self):
        self.kept = len(self.frames)
        self.frames, self.between = self._manoeuvre()


@pytest.mark.parametrize("motion,kw", [("c-turn", {"angle": 150.0}), ("s-turn", {})])
def test_snapshots_span_the_manoeuvre(tmp_path, motion, kw):
    sim = motion_setup(motion, **kw)
    sink = Keep(tmp_path / "x.png")
    sim.run(4.0, 30.0, [sink])
    cruise = sim.library.id("cruise")
    times = np.array([f.time for f in sink.frames])
    # the manoeuvre ends where the fish cruises again; snapshots start with it and end just after it
    assert len(times) == 5
    assert times[0] == 0.0 and sink.frames[-1].motion[0] == cruise
    assert sink.frames[-2].motion[0] != cruise
    assert times[-1] < 2.5  # not spread over the 4 s run, most of which is cruising on
    assert sink.kept < 0.7 * 121  # frames after the manoeuvre are not kept
    assert sink.between[0] is sink.frames[0] and sink.between[-1] is sink.frames[-1]
    assert not list(tmp_path.iterdir())  # nothing written by this stand-in
