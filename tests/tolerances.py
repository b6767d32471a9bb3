"""The suite's tolerances for results that agree only to rounding, each with the size of the effect.

Bitwise equality is asserted where the promise is bitwise: the same computation in the same process
on the same build and machine (determinism, ``tests/test_determinism.py``; a pattern cut in chunks or
windows where the code computes each sample alone; lossless CSV ⇄ MCAP round trips). What one machine
computed and another compares (the shipped samples, golden files), and what two different paths
compute (the compiled loop against its Python reference, windows against the whole pattern, a CoM file
against its body file) agree to rounding only, and rounding changes with the BLAS kernels
(``OPENBLAS_CORETYPE``), numpy's SIMD targets (``NPY_DISABLE_CPU_FEATURES``) and the compiler's
contraction into fused multiply-adds. ``tests/portability/run.sh`` (``make portability``) runs the
suite on each of those.
"""

from __future__ import annotations

import numpy as np

PATTERN_ATOL = 1e-9
"""[m, rad, N, N·m] a pattern computed on another machine or along another path, on every column but t
(exact): the shipped samples regenerated here (their generator's gains come from a Riccati solve in
LAPACK/BLAS) differ from the files by up to 2.1e-11 m (the walk's zmp_x; 1.7e-11 m with
``OPENBLAS_CORETYPE=Nehalem``); the 6 km/h run compensated with the compiled loop built with fused
multiply-adds against the Python reference by 2.2e-11 m (zmp_x, through the stages after the loop).
Any change of a generator or a stage moves these by micrometres or more."""
PATTERN_RTOL = 1e-9
"""Relative part of the pattern comparison, for the forces: the regenerated run's F_z differs by 7.1e-9 N
of 490 N (it is m·z̈ of those positions), the compensated run's mdfd_fx by 1.1e-9 N."""

LOOP_RTOL = 1e-12
"""The compiled loop against its Python reference, per quantity relative to its largest magnitude. Built as
pyproject.toml says (``-ffp-contract=off``) the two agree exactly on x86-64; a build that contracts
``a·b + c`` into fused multiply-adds (``-ffp-contract=fast -march=native``) rounds those once instead
of twice: measured up to 8e-15 of the largest value (moments of 14.7 N·m 1.1e-13 N·m apart;
``tests/portability/run.sh fma``)."""
LOOP_ATOL = 1e-15
"""[m, rad, N, N·m; m·s, rad·s for the integrals] plus this: a plane's flywheel where its moment limit does
not bind is zero in exact arithmetic, in floats the residue of ``m − base − stab`` (moments of ~10 N·m,
rounding 1e-15 N·m), angles of ±1e-19 rad whose every bit changes with the rounding; measured up to
2.4e-17 apart. The states otherwise reach 1e-3 – 1e-1."""

LIMITER_ZMP_ATOL = 2e-9
"""[m] the ZMP FF-3's limiter returns (:func:`~gaitfix.compensation.loop.limiter.limit_support`) from inputs
that agree to rounding, along two paths (the compiled loop built with fused multiply-adds against the Python
reference): the point of a polygon's edge nearest to a ZMP that friction moved, both computed from rounded
inputs. The bound is the one the 2-D Fig. 10 rule needed for its bisected ties (2.2e-9 m), which the nearest
point stays well within. Built as pyproject.toml says, the two paths agree exactly."""
LIMITER_RTOL = 1e-7
"""The compiled loop against its Python reference where FF-3's 2-D limiter binds, relative to each output's
largest magnitude as :data:`LOOP_RTOL`: a ZMP :data:`LIMITER_ZMP_ATOL` apart against ZMP offsets
``p − q`` of 2 cm or more — moments ``(p − q) F_z``, the forces and states they drive (the slide's
conditioning grows with d*, the distance friction leaves between the ZMP and what the pendulum reaches,
which is then of centimetres). Measured with fused multiply-adds: up to 4.1e-8 (moments of 1.25 N·m
5.1e-8 N·m apart at F_z = 50 N: ZMPs 1.0e-9 m apart), flywheel angles of 9.3e-5 rad 1.0e-14 rad apart."""
LIMITER_ATOL = 1e-12
"""[N, N·m, m, rad; m·s, rad·s for the integrals] plus this, where FF-3's 2-D limiter binds: a force zero
in exact arithmetic (the pendulum's point b = clamp(q, B) at z) is the residue ``(z − b) F_z / h`` of a ZMP
one ulp apart (≤ 2.2e-16 m within 1 m), with ``F_z / h`` up to 2500 N/m: 5.5e-13 N. Measured 5.1e-15 N."""

REPORT_UNITS = {"_mm": 1e-4, "_mrad": 1e-4, "_nm": 1e-4, "_n": 1e-4, "ratio": 1e-6, "fraction": 1e-6}
"""A report summary's rounding by key ending (gaitfix/reporting/sections.py: 4 decimals of mm, mrad, N, N·m;
6 of ratios): values from inputs that agree to rounding may round to neighbours, one unit apart. Measured:
body columns moved by 1e-11 m move the sample walk's report by one unit (max_mm 23.8019 → 23.8020)."""
REPLAY_UNITS = {"_mm": 1e-3, "_mrad": 1e-3, "ratio": 1e-4, "_m": 1e-6, "_rad": 1e-6}
"""A replay summary's rounding (gaitfix/replay/metrics.py: 3 decimals of mm and mrad, 4 of ratios, 6 of m
and rad). Measured: body x, y moved by one ulp at random leave a 3-step walk's replay summary unchanged;
moved by 1e-11 m they move its placement and tracking figures by up to 3 units."""
SUMMARY_RTOL = 1e-9
"""Unrounded summary floats (a joint's worst value [rad]) from inputs that agree to rounding."""


def assert_patterns_close(got, expected, atol: float = PATTERN_ATOL, rtol: float = PATTERN_RTOL,
                          limited_fz: float = 0.0, limited_h: float = 1.0) -> None:
    """Same columns in the same order, t exactly, every other column within ``atol + rtol·|expected|``
    (as ``gaitfix diff`` compares). ``limited_fz`` [N], ``limited_h`` [m]: the largest F_z and the least
    pendulum height of a pattern whose moments and forces (``mdfd_m*`` [N·m], ``mdfd_f*`` [N]) came
    through FF-3's 2-D limiter along two paths: a ZMP :data:`LIMITER_ZMP_ATOL` apart adds
    ``LIMITER_ZMP_ATOL · F_z`` to the moments' atol and ``LIMITER_ZMP_ATOL · F_z / h`` to the forces'."""
    from gaitfix.pattern.diff import compare_patterns

    assert list(got.columns) == list(expected.columns)
    others = [name for name in expected.columns if name != "t"]
    slide = LIMITER_ZMP_ATOL * limited_fz
    groups = [(["t"], 0.0, 0.0),
              ([name for name in others if not (slide and name.startswith("mdfd_"))], atol, rtol),
              ([name for name in others if slide and name.startswith("mdfd_m")], atol + slide, rtol),
              ([name for name in others if slide and name.startswith("mdfd_f")], atol + slide / limited_h, rtol)]
    for columns, a, r in groups:
        if not columns:
            continue
        diff = compare_patterns(got, expected, atol=a, rtol=r, columns=columns)
        assert diff.equal, f"{diff.count} values beyond atol {a:g}, rtol {r:g}: first {diff.first}, worst {diff.worst}"


def assert_loop_close(got, expected, err_msg: str = "", rtol: float = LOOP_RTOL, atol: float = LOOP_ATOL) -> None:
    """Loop outputs (arrays) equal to ``rtol`` of the expected array's largest magnitude plus ``atol``
    (:data:`LOOP_RTOL`, :data:`LOOP_ATOL`; :data:`LIMITER_RTOL`, :data:`LIMITER_ATOL` where FF-3's 2-D
    limiter binds), NaN where NaN."""
    got, expected = np.asarray(got, dtype=float), np.asarray(expected, dtype=float)
    scale = np.max(np.abs(expected), initial=0.0, where=np.isfinite(expected))
    np.testing.assert_allclose(got, expected, rtol=0, atol=rtol * scale + atol, err_msg=err_msg)


def assert_states_close(got, expected, rtol: float = LOOP_RTOL, atol: float = LOOP_ATOL) -> None:
    """Two :class:`~gaitfix.compensation.loop.feedforward.LoopState`: each plane state's three values as
    :func:`assert_loop_close` compares arrays."""
    for kind in ("pendulums", "flywheels"):
        for a, b in zip(getattr(got, kind), getattr(expected, kind), strict=True):
            values = [(a.current, b.current), (a.previous, b.previous), (a.integral, b.integral)]
            assert_loop_close(*zip(*values), err_msg=kind, rtol=rtol, atol=atol)


def assert_summaries_close(got, expected, units: dict = REPORT_UNITS, where: str = "") -> None:
    """Two summaries (JSON-like) equal but for rounding: the same keys in the same order, strings, integers,
    booleans and list lengths; floats within one unit of their rounding (``units`` by key ending,
    :data:`REPORT_UNITS` or :data:`REPLAY_UNITS`), else (unrounded) within :data:`SUMMARY_RTOL`."""
    if isinstance(expected, dict):
        assert isinstance(got, dict) and list(got) == list(expected), where
        for key, value in expected.items():
            assert_summaries_close(got[key], value, units, f"{where}.{key}")
    elif isinstance(expected, list):
        assert isinstance(got, list) and len(got) == len(expected), where
        for i, (a, b) in enumerate(zip(got, expected)):
            assert_summaries_close(a, b, units, f"{where}[{i}]")
    elif isinstance(expected, float) and not isinstance(got, bool) and isinstance(got, (int, float)):
        key = where.rsplit(".", 1)[-1]
        unit = next((u for ending, u in units.items() if key.endswith(ending)), 0.0)
        assert abs(got - expected) <= unit * (1 + 1e-9) + SUMMARY_RTOL * abs(expected), (where, got, expected)
    else:
        assert type(got) is type(expected) and got == expected, (where, got, expected)
