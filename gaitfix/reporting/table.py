"""The human-readable report table printed on stdout."""

from __future__ import annotations


def report_rows(summary: dict) -> list[tuple[str, str]]:
    """A report's JSON object as (section, text) rows: the content of :func:`format_report`."""
    err, fr, sup, shift, fl, jl = (
        summary[k] for k in ("zmp_error", "friction", "support", "zmp_shift", "flight", "joint_limits")
    )
    rows = [
        ("pattern", f"{summary['pattern']}  ({summary['samples']} samples, {summary['duration_s']:.3f} s)"),
        ("robot", summary["robot"]),
        ("considered", f"{summary['considered_samples']} samples (a foot in contact, F_z > "
                       f"{summary['min_force']:g} m g)"),
        ("ZMP error max", f"{err['max_mm']:8.2f} mm at t={err['t_max_s']:.3f} s   "
                          f"(|x| {err['max_x_mm']:.2f}, |y| {err['max_y_mm']:.2f} mm)"),
        ("ZMP error RMS", f"{err['rms_mm']:8.2f} mm   (x {err['rms_x_mm']:.2f}, y {err['rms_y_mm']:.2f} mm)"),
        ("transitions", f"{summary['transitions']['samples']} samples in contact below the force threshold "
                        f"(touchdown, lift-off): max |M| {summary['transitions']['max_moment_nm']:.2f} N·m, "
                        f"max error {summary['transitions']['max_mm']:.1f} mm"),
        ("friction", f"worst |F_xy|/F_z {fr['worst_ratio']:.3f} (mu {fr['mu']:g}), {fr['violations']} violations"),
        ("support", f"desired ZMP outside {sup['desired_outside']}, detailed-model ZMP outside "
                    f"{sup['real_outside']}, min margin {sup['min_margin_mm']:.1f} mm"),
        ("ZMP shift", f"max {shift['max_mm']:.2f} mm, RMS {shift['rms_mm']:.2f} mm"),
        ("flight", f"{fl['samples']} samples, max |F| {fl['max_force_n']:.2f} N "
                   f"({100 * fl['max_force_fraction']:.2f}% of the weight)"),
        ("joint limits", f"{jl['position_violations']} position, {jl['velocity_violations']} velocity, "
                         f"{jl.get('effort_violations', 0)} effort violations"),
    ]
    if jl.get("worst_effort_joint") is not None:
        rows.append(("", f"worst |τ|/effort {jl['worst_effort_ratio']:.3f} ({jl['worst_effort_joint']} at "
                         f"t={jl['t_worst_effort_s']:.3f} s); worst |q̇|/velocity {jl['worst_velocity_ratio']:.3f}"
                         + (f" ({jl['worst_velocity_joint']})" if jl.get("worst_velocity_joint") else "")))
    if jl.get("no_effort_limit"):
        rows.append(("", f"no effort limit in the URDF (not counted): {', '.join(jl['no_effort_limit'])}"))
    for worst in jl["worst"]:
        rows.append(("", f"{worst['joint']} {worst['kind']} {worst['value']:.3f} beyond {worst['limit']:.3f} "
                         f"at t={worst['t_s']:.3f} s"))
    return rows


def format_report(summary: dict) -> str:
    """A few aligned lines summarising a report's JSON object."""
    rows = report_rows(summary)
    width = max(len(name) for name, _ in rows)
    return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)


STAGE_HEADER = ("stage", "max [mm]", "RMS [mm]", "friction viol.", "ZMP outside (des/real)", "shift max/RMS [mm]",
                "|pend| max [mm]", "|wheel| max [mrad]", "worst |τ|/effort", "effort/vel. viol.")
"""The columns of :func:`stage_rows`."""


def stage_rows(summary: dict) -> list[tuple[str, ...]]:
    """A compensation's JSON object as one row per stage (input, knee, ff, fb, refine).

    The columns are :data:`STAGE_HEADER`'s; :func:`format_stages` aligns them.
    """
    rows = []
    for name, stage in summary["stages"].items():
        err, sup, shift = stage["zmp_error"], stage["support"], stage["zmp_shift"]
        rows.append((
            name,
            f"{err['max_mm']:.2f}",
            f"{err['rms_mm']:.2f}",
            str(stage["friction"]["violations"]),
            f"{sup['desired_outside']} / {sup['real_outside']}",
            f"{shift['max_mm']:.2f} / {shift['rms_mm']:.2f}",
            f"{stage.get('pendulum_max_mm', 0.0):.2f}",
            f"{stage.get('flywheel_max_mrad', 0.0):.2f}",
            *effort_cells(stage["joint_limits"]),
        ))
    return rows


def effort_cells(limits: dict) -> tuple[str, str]:
    """A stage's effort columns: its worst ``|τ| / effort`` (and joint), and its effort / velocity violations."""
    joint = limits.get("worst_effort_joint")
    worst = "–" if joint is None else f"{limits['worst_effort_ratio']:.3f} {joint}"
    return worst, f"{limits.get('effort_violations', 0)} / {limits['velocity_violations']}"


def padding_note(summary: dict) -> str | None:
    """What a compensation says about the rest it added, or None when it added none."""
    padded = summary.get("padded_s", 0.0)
    if not padded:
        return None
    if not summary.get("at_rest", True):
        return (f"(the input was padded with {padded:g} s of rest, the most gaitfix adds; the compensation models "
                "were still moving at its end)")
    return f"(the input was padded with {padded:g} s of rest so that the compensation models end at rest)"


def format_stages(summary: dict) -> str:
    """The before/after table of a compensation: one row per stage (input, knee, ff, fb, refine)."""
    lines = aligned([STAGE_HEADER, *stage_rows(summary)])
    notes = [note for note in (padding_note(summary), knee_summary_note(summary)) if note]
    return "\n".join([*lines, *notes])


def knee_summary_note(summary: dict) -> str | None:
    """What the knee stage compensated (:func:`knee_note`), or None without it."""
    return knee_note(summary["knee"]) if "knee" in summary else None


def aligned(rows: list[tuple[str, ...]]) -> list[str]:
    """Rows of cells as lines: the first column left-aligned, the others right-aligned, two spaces apart."""
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    return ["  ".join(cell.rjust(w) if i else cell.ljust(w) for i, (cell, w) in enumerate(zip(row, widths)))
            for row in rows]


BATCH_HEADER = ("file", "status", "before max/RMS [mm]", "after max/RMS [mm]", "time [s]")
"""The columns of :func:`format_batch`."""


def format_batch(results) -> str:
    """The summary of a batch: per file (:class:`gaitfix.cli.batch.FileResult`) its status, the max and RMS
    ZMP error of input and output (``–`` where there is none) and the wall time."""
    def errors(pair) -> str:
        return "–" if pair is None else f"{pair[0]:.2f} / {pair[1]:.2f}"

    rows = [(r.source, r.status, errors(r.before), errors(r.after), f"{r.seconds:.1f}") for r in results]
    return "\n".join(aligned([BATCH_HEADER, *rows]))


def knee_note(entry: dict) -> str:
    """One line for the stage table from a :meth:`~gaitfix.compensation.knee.choice.KneeChoice.summary`: the reference used and why."""
    text = "telescopic reference (Eq. 15/16)" if entry["reference"] == "telescopic" else "none, the pattern passes through"
    declared = entry["pattern_model"]
    if declared != "auto":
        return f"(knee: {text}, as declared: pattern model {declared})"
    measured = entry.get("auto")
    if measured is None:
        return f"(knee: {text}, pattern model auto)"
    if "diverged" in measured:
        which = "with" if measured["diverged"] == "telescopic" else "without"
        return f"(knee: {text}; pattern model auto: the run {which} the knee stage diverged)"
    (e_in, r_in), (e_k, r_k) = measured["input_mm"], measured["knee_mm"]
    (s_k, q_k), (s_o, q_o) = measured["shift_knee_mm"], measured["shift_off_mm"]
    verdict = "kept" if entry["reference"] == "telescopic" else "not kept"
    rows = measured.get("shift_off_rows")
    without = "without it" if rows is None else f"without it on its first {rows} rows (its max no less on all)"
    return (f"(knee: {text}; pattern model auto: telescopic {verdict}, its error {e_k:.2f} / {r_k:.2f} mm "
            f"against the input's {e_in:.2f} / {r_in:.2f}, its shift {s_k:.2f} / {q_k:.2f} mm against "
            f"{s_o:.2f} / {q_o:.2f} {without}; max / RMS)")
