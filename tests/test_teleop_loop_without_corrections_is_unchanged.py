"""With neither correction set (``LoopConfig.reconfigure`` and ``LoopConfig.correction`` None,
the defaults), a run is bit-identical to the loop before either existed.

The frozen run, ``tests/golden/teleop_loop_reach_place.npz``, was written by the loop of commit
fcc200d (the last without them) on ``teleop_loop_cases.golden_run``'s case: the reach/place
task, the ideal follower, the true posture, a fixed suggestion, alpha 0.5, 1.5 s. The comparison
is exact (``assert_array_equal``): the same program on the same XLA build gives the same bits.
A new XLA build or CPU may round differently; then the file is written again from that commit
(``JAX_ENABLE_X64=1 python tests/teleop_loop_cases.py PATH`` with that commit's ``teleop``
first on the path, run from outside the checkout).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import teleop_loop_cases as C

GOLDEN = Path(__file__).parent / "golden" / "teleop_loop_reach_place.npz"


def test_the_run_is_bit_identical_to_the_frozen_one():
    want = np.load(GOLDEN)
    run = C.golden_teleop_run()
    for field in C.GOLDEN_FIELDS:
        np.testing.assert_array_equal(np.asarray(getattr(run, field)), want[field],
                                      err_msg=field)
    # and the new records say that nothing was corrected
    assert np.all(run.engaged) and not np.any(run.n_pauses) and not np.any(run.n_corrections)
    assert np.all(np.isnan(run.q_resume))
    np.testing.assert_array_equal(run.scale, np.ones((len(run.t), 3)))
