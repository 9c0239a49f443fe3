"""A flexible joint beside changed spires in the diagnosis' model (issue 14's doubles): seed 11's
case 32 (the upper springs' spires 2 → 1 beside both hips' joints at 515.6 N·m/rad) was diagnosed
as the spires and the top beam × 0.311 (spurious; the truth resolved 0.00 σ, 300 σ² per mode
from the final model): every model with the spires changed had the joints rigid again. The
engine's variant makes the joints flexible, then the spires; changing the spires rebuilt every
rigid link from the nominal's (``FEModel.with_inactive_spires``), the joints' included, so that a
joint beside any spires value but the null was no effect at all. The virtual test, which applied
the spires first, had the joint; the model of the truth fitted it 42.6 of log evidence worse than
spires and a top beam a third as stiff (measured on main 759209d)."""

from __future__ import annotations

import numpy as np

from correlation.diagnose.engine import JOINT_TRANSLATIONAL
from correlation.virtual.effects import InactiveSpires, JointFlexibility, apply_effects
from diag_helpers import truth_test
from ema.threads import serial_blas


def test_a_flexible_joint_beside_changed_spires_is_the_exact_model(lab):
    spires, joints = lab.candidate("spires:upper_springs"), lab.candidate("joint:hip_joints")
    truth = apply_effects(lab.nominal, [InactiveSpires(s, 1.0) for s in spires.members]
                          + [JointFlexibility(j, JOINT_TRANSLATIONAL, 515.6) for j in joints.members]).model
    with serial_blas():
        alone = lab.engine.predict([(spires, 1.0)], 0.6, 8e-4)
        both = lab.engine.predict([(spires, 1.0), (joints, 515.6)], 0.6, 8e-4)
        exact, _ = truth_test(lab, truth)
    f_alone, f_both, f_exact = (p.frequency[(p.frequency > 0.8) & (p.frequency < 40.0)] for p in (alone, both, exact))
    assert f_alone.size == f_both.size == f_exact.size == 21
    # the reduced model of both effects is the exact one: measured 4.1e-8 relative at most
    # (main: the spires alone, 1.05 % off the exact modes)
    assert np.max(np.abs(f_both / f_exact - 1)) < 1e-6
    # the joints move the modes beside the spires: measured up to 1.04 % (main: 3.9e-8)
    assert np.max(np.abs(f_both / f_alone - 1)) > 0.01
