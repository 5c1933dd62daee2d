"""The lateral solutions at a dual phase's Chebyshev nodes (``docs/method.md`` §6–7, §10): the
numpy phase map records them as it goes (as the compiled loop does), and they are what
:class:`~footplan.dynamics.moving_pivot.DualPhaseMotion` computes from its pieces — the line
pieces' own node values bit for bit, a blend piece's interpolated to rounding."""

from __future__ import annotations

import numpy as np
import pytest

import footplan
from footplan.dynamics import moving_pivot
from footplan.dynamics.blend_pivot import BlendBasis
from footplan.motion.schedule import DualPhase
from footplan.scenario.generators import rough_blocks

from .scenarios import blended_scenario


@pytest.mark.parametrize(
    "scenario",
    [
        footplan.scenario_from_dict(rough_blocks(20, 2012)),
        footplan.scenario_from_dict(
            dict(
                rough_blocks(20, 2012),
                com_surface={**rough_blocks(20, 2012)["com_surface"], "allow_impulses": True},
            )
        ),
        blended_scenario(5, steps=4, dual=True),
    ],
    ids=["smooth", "kinked", "blended"],
)
def test_recorded_node_bases_are_the_pieces_own(scenario, monkeypatch):
    monkeypatch.setenv("FOOTPLAN_NUMBA", "0")
    duals = [ph for ph in footplan.plan(scenario).motion.phases if isinstance(ph, DualPhase)]
    assert duals
    blends = 0
    for ph in duals:
        m = ph.motion
        assert m.node_lateral is not None and np.isfinite(m.node_lateral).all()
        fresh = moving_pivot.DualPhaseMotion(
            step=m.step,
            duration=m.duration,
            trailing=m.trailing,
            leading=m.leading,
            pieces=m.pieces,
            node_sagittal=m.node_sagittal,
        )
        moving_pivot._prepare_node_bases([fresh])
        reference = fresh._node_bases  # (8, M+1), from the piece holding each node
        for piece, nodes in zip(m.pieces, m._node_slices, strict=True):
            got, want = m.node_lateral[:, nodes], reference[:, nodes]
            if isinstance(piece.basis, BlendBasis):
                blends += 1
                np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-15 * np.abs(want).max())
            else:
                np.testing.assert_array_equal(got, want)
    assert blends or scenario.com_surface.allow_impulses
