"""The HTML page of the hinge-axis report, rendered from the content of ``report.json``.

:func:`render_html` takes the dictionary that :meth:`analysis.report.Report.to_dict` returns (and
``report.json`` holds) and the figures as PNG bytes. Every number in a table is looked up in that
dictionary by a path such as ``fisher/crlb_deg/0``, and the cell carries the path as its ``data-key``
attribute, so a reader (or a test) can trace each number to the JSON. The page is self-contained: the
style sheet is inline, the figures are ``data:image/png;base64`` URIs, and nothing is fetched.
"""

from __future__ import annotations

import base64
import html
import json
from collections.abc import Iterable, Mapping
from typing import Any

__all__ = ["FIGURE_CAPTIONS", "VERDICT_WORDS", "lookup", "render_html"]

#: The verdict in words.
VERDICT_WORDS = {
    "unique": "identifiable: one distinct solution",
    "up_to_sign": "identifiable up to the sign pairing (j1, j2) vs (j1, -j2)",
    "not_identifiable": "NOT identifiable from this motion",
}

#: Figure titles and captions (how to read each figure).
FIGURE_CAPTIONS = {
    "signals": (
        "Signals of both IMUs",
        "Angular rates (top, rad/s) and specific forces (bottom, m/s<sup>2</sup>) of IMU 1 (left) and "
        "IMU 2 (right), each in its own sensor frame; x, y, z in red, green, blue. Grey spans are the rest "
        "phases the estimator detected (both sensors still); the gyroscope biases are estimated there. Good "
        "calibration data show clear rotations of each segment about the joint and several different poses.",
    ),
    "information": (
        "Information over time",
        "Share of the Fisher information each window contributes, trace(F<sub>w</sub> F<sup>-1</sup>)/4, "
        "in per cent (the bars sum to 100 %); the red line is the cumulative share. Tall bars mark the "
        "motion that determines the axes; windows near zero (rest, rigid-body motion) add nothing. A "
        "report whose information comes from one short burst rests on little data.",
    ),
    "landscape": (
        "Error landscape (the paper's reduced error map)",
        "e<sub>min</sub>(theta2, phi2): the normalised error of both constraints minimised over j1, for "
        "each direction j2 on a grid (dark = small). One distinct minimum means identifiable; two minima "
        "a half turn apart in phi2 mean unique only up to the sign pairing; a flat map means not "
        "identifiable. Red circles: distinct minima; red cross: global minimum; star: the estimate; dashed "
        "lines: the truth (white) and its sign-flipped pairing (grey), when known.",
    ),
    "residuals": (
        "Residuals over time",
        "Gyroscope residual |w1 x j1| - |w2 x j2| (rad/s) and accelerometer residual j1'a1 - j2'a2 "
        "(m/s<sup>2</sup>) at the estimate, on the signals as the estimator fits them (gyroscope biases "
        "removed, spikes replaced, low-passed); grey: the same on the unfiltered signals. Both should "
        "look like noise around zero. The accelerometer residual grows during fast motion (lever-arm "
        "accelerations, which the estimator down-weights); the dashed line is the constant offset "
        "(accelerometer biases projected on the axis) the estimator absorbs. Structure that repeats with "
        "the motion hints at a model error: a loose sensor, soft tissue, or a joint that is not a hinge.",
    ),
}

_CSS = """
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; margin: 0; color: #1b1b1b;
       background: #fafafa; line-height: 1.45; }
main { max-width: 1080px; margin: 0 auto; padding: 1.2em 1.6em 3em; background: #fff; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; }
h2 { font-size: 1.25em; border-bottom: 1px solid #ddd; padding-bottom: 0.2em; margin-top: 1.8em; }
h3 { font-size: 1.05em; margin-bottom: 0.3em; }
.meta, .note, figcaption, .skipped { color: #555; font-size: 0.92em; }
nav ol { columns: 2; font-size: 0.95em; }
table { border-collapse: collapse; margin: 0.6em 0 1em; font-size: 0.92em; }
th, td { border: 1px solid #d6d6d6; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }
thead th { background: #f0f0f0; }
th[scope=row] { font-weight: normal; background: #fafafa; white-space: nowrap; }
td.num { font-family: Menlo, Consolas, monospace; white-space: nowrap; }
td.ok { color: #17692f; font-weight: bold; }
td.bad { color: #b3261e; font-weight: bold; }
.verdict { border-left: 6px solid; padding: 0.6em 1em; margin: 1em 0; }
.v-unique { border-color: #2e8540; background: #eef7f0; }
.v-up_to_sign { border-color: #c98a00; background: #fff7e6; }
.v-not_identifiable { border-color: #b3261e; background: #fdeeee; }
.verdict h2 { border: none; margin-top: 0.2em; }
figure { margin: 1em 0 1.6em; }
figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
"""


# --------------------------------------------------------------------------------------------------
# Cells
# --------------------------------------------------------------------------------------------------


def lookup(content: Mapping[str, Any], key: str) -> Any:
    """The value at a path such as ``"fisher/crlb_deg/0"`` (list indices as integers).

    Raises
    ------
    KeyError
        If the path does not exist.
    """
    value: Any = content
    for part in key.split("/"):
        if isinstance(value, list):
            try:
                value = value[int(part)]
            except (ValueError, IndexError):
                raise KeyError(key) from None
        elif isinstance(value, Mapping) and part in value:
            value = value[part]
        else:
            raise KeyError(key)
    return value


def _esc(text: Any) -> str:
    return html.escape(str(text), quote=True)


def _format(value: Any, fmt: str) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return format(value, fmt)
    if isinstance(value, list):
        return "[" + ", ".join(_format(v, fmt) for v in value) + "]"
    if isinstance(value, Mapping):
        return json.dumps(value)
    return str(value)


#: Kinds of a quantity cell other than a formatted number (see :meth:`_Cells.quantities`).
_TEXT = "text"
_MARK = "mark"


class _Cells:
    """Table cells whose values come from the content dictionary (each tagged with its path)."""

    def __init__(self, content: Mapping[str, Any]) -> None:
        self.content = content

    def get(self, key: str, default: Any = None) -> Any:
        try:
            return lookup(self.content, key)
        except KeyError:
            return default

    def _cell(self, key: str, fmt: str, cls: str) -> str:
        try:
            value = lookup(self.content, key)
        except KeyError:  # a sub-report without this entry: say so rather than fail the whole page
            return f'<td class="{cls} missing">n/a</td>'
        return f'<td class="{cls}" data-key="{_esc(key)}">{_esc(_format(value, fmt))}</td>'

    def num(self, key: str, fmt: str = ".4g") -> str:
        """A number (or a list of numbers) in a monospace cell; ``n/a`` when the entry is missing."""
        return self._cell(key, fmt, "num")

    def text(self, key: str) -> str:
        """A string from the content."""
        return self._cell(key, "", "text")

    def mark(self, key: str) -> str:
        """``ok`` / ``!!`` for a boolean."""
        ok = bool(self.get(key))
        return f'<td class="{"ok" if ok else "bad"}" data-key="{_esc(key)}">{"ok" if ok else "!!"}</td>'

    def quantities(self, under: str, spec: Iterable[tuple[str, ...]]) -> list[str]:
        """Rows of a quantity table, one per ``(label, entry, note)`` or ``(label, entry, note, kind)``.

        ``entry`` is the path of the value below ``under`` (the whole path when ``under`` is empty);
        ``kind`` is the number format (``".4g"`` when omitted), :data:`_TEXT` for a string or
        :data:`_MARK` for a boolean shown as ``ok`` / ``!!``.
        """
        rows = []
        for label, entry, note, *kind in spec:
            key = f"{under}/{entry}" if under else entry
            fmt = kind[0] if kind else ".4g"
            cell = self.text(key) if fmt == _TEXT else self.mark(key) if fmt == _MARK else self.num(key, fmt)
            rows.append(_row(label, cell, note))
        return rows


def _row(label: str, cell: str, note: str = "") -> str:
    return f'<tr><th scope="row">{label}</th>{cell}<td class="note">{note}</td></tr>'


def _table(rows: Iterable[str], header: Iterable[str] = ("quantity", "value", "meaning")) -> str:
    head = "".join(f"<th>{h}</th>" for h in header)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>"


def _figure(figures: Mapping[str, bytes], name: str, number: int) -> str:
    if name not in figures:
        return ""
    title, caption = FIGURE_CAPTIONS[name]
    data = base64.b64encode(figures[name]).decode("ascii")
    return (
        f'<figure id="fig-{name}"><img id="{name}" alt="{_esc(title)}" src="data:image/png;base64,{data}">'
        f"<figcaption><b>Figure {number}. {title}.</b> {caption}</figcaption></figure>"
    )


def _skipped(c: _Cells, part: str) -> str:
    return f'<p class="skipped">Skipped: {_esc(c.get(f"skipped/{part}", "not available"))}.</p>'


# --------------------------------------------------------------------------------------------------
# Sections
# --------------------------------------------------------------------------------------------------


def _verdict(c: _Cells) -> str:
    verdict = c.get("estimate/identifiability")
    reasons = "".join(f"<li>{_esc(r)}</li>" for r in c.get("estimate/reasons", []))
    advice = c.get("identifiability/advice", [])
    todo = (
        "<ul>" + "".join(f"<li>{_esc(a)}</li>" for a in advice) + "</ul>"
        if advice
        else "<p>Nothing: the findings below raise no problem.</p>"
    )
    rows = c.quantities("estimate", [
        ("j1 (IMU 1 frame)", "j1", "unit axis", ".6f"),
        ("j2 (IMU 2 frame)", "j2", "unit axis, same physical direction as j1", ".6f"),
        ("std of j1", "j1_std_deg", "deg, Cramer-Rao with the systematic parts (n/a when not identifiable)"),
        ("std of j2", "j2_std_deg", "deg"),
        ("axis wander", "axis_wander_deg", "deg, part of both stds (soft mounts; n/a: hinge model held)"),
    ])  # fmt: skip
    return (
        f'<section id="verdict" class="verdict v-{_esc(verdict)}">'
        f'<h2>Verdict: <span data-key="estimate/identifiability" data-value="{_esc(verdict)}">'
        f"{_esc(VERDICT_WORDS.get(verdict, verdict))}</span></h2>"
        f'<p data-key="estimate/message">{_esc(c.get("estimate/message"))}</p>{_table(rows)}'
        f"<h3>Why</h3><ul>{reasons}</ul><h3>What to do</h3>{todo}</section>"
    )


def _overview(c: _Cells, figures: Mapping[str, bytes]) -> str:
    phases = c.get("trial/rest_phases_s", [])
    rows = c.quantities("", [
        ("samples", "trial/n_samples", ""),
        ("sampling rate", "trial/sampling_rate_hz", "Hz"),
        ("duration", "trial/duration_s", "s"),
        ("rest detected", "trial/rest_s", f"s, in {len(phases)} phase(s) (grey in Figure 1)"),
        ("gyroscope bias source", "estimate/bias_source", "rest, sensor_rest, given, or none", _TEXT),
        ("gyroscope bias, IMU 1", "estimate/gyr1_bias_rad_s", "rad/s, removed"),
        ("gyroscope bias, IMU 2", "estimate/gyr2_bias_rad_s", "rad/s, removed"),
        ("gyroscope bias drift", "estimate/gyr_bias_change_rad_s",
         "rad/s, IMU 1 then IMU 2, first to last rest phase (interpolated between them)"),
        ("axis std from the bias left", "estimate/bias_axis_std_deg", "deg, j1 and j2 (part of the std)"),
        ("peak rate, IMU 1", "trial/peak_rate1_rad_s", "rad/s (bias removed)"),
        ("peak rate, IMU 2", "trial/peak_rate2_rad_s", "rad/s (bias removed)"),
        *((f"metadata: {_esc(name)}", f"trial/metadata/{name}", "", _TEXT)
          for name in c.get("trial/metadata", {})),
    ])  # fmt: skip
    excitation = c.quantities("identifiability/content", [
        ("only segment 1 moving", "only_segment1_s", "s (sequential motion, R3)"),
        ("only segment 2 moving", "only_segment2_s", "s (R3)"),
        ("both segments moving", "both_moving_s", "s"),
        ("planarity, segment 1", "planar1", "share of squared rate about one axis (R4)"),
        ("planarity, segment 2", "planar2", "1 = planar"),
        ("rate ratio |w1|/|w2| variation", "rate_ratio_cv", "coefficient of variation (R4)"),
        ("peak relative rate", "relative_rate_rad_s", "rad/s (R1: no relative motion)"),
        ("accelerometer rank (slow poses)", "acc_rank", "of 6; 5 means the poses alone suffice (R2)"),
        ("slow samples", "acc_rows", "samples in that rank test"),
        ("largest axis elevation", "max_elevation_deg",
         "deg above horizontal; near 0 the sign pairing is unresolved"),
    ])  # fmt: skip
    return (
        '<section id="data"><h2>1. Data</h2>'
        f"{_table(rows)}<h3>Excitation (what the motion contained)</h3>{_table(excitation)}"
        f"{_figure(figures, 'signals', 1)}</section>"
    )


def _estimate(c: _Cells) -> str:
    e = "estimate"
    rows = c.quantities(e, [
        ("j1 (IMU 1 frame)", "j1", "", ".6f"),
        ("j2 (IMU 2 frame)", "j2", "", ".6f"),
        ("std of j1", "j1_std_deg",
         "deg: Cramer-Rao (scaled by the reduced chi-square) or combined, with the bias left and the axis "
         "wander in quadrature"),
        ("std of j2", "j2_std_deg", "deg"),
        ("axis wander", "axis_wander_deg", "deg, the cross-check's hinge residual beyond an exact hinge's"),
        ("accelerometer tilt", "acc_tilt_deg",
         "deg, the mount tilt the accelerometer weights allowed for (n/a: rigid weights)"),
        ("cost", "cost", "chi-square units"),
        ("reduced chi-square", "evidence/reduced_chi_square", "about 1 when the noise model fits"),
        ("gyroscope residual RMS", "gyr_rms_rad_s", "rad/s"),
        ("accelerometer residual RMS", "acc_rms_m_s2", "m/s<sup>2</sup>"),
        ("accelerometer offset", "acc_offset_m_s2", "m/s<sup>2</sup>, nuisance parameter"),
        ("samples used", "n_samples_used", ""),
        ("information rank", "evidence/information_rank", "of 4"),
        ("flat directions", "evidence/flat_directions", "along which the cost does not rise"),
        ("lifted gyroscope rank", "evidence/lifted_rank", "of 10"),
        ("sign-pairing cost gap", "evidence/sign_cost_gap", "cost of (j1, -j2) minus the chosen one"),
        ("solver status", "status", "", _TEXT),
        ("converged", "success", "", _MARK),
        ("IPOPT solves", "n_solves", ""),
        ("IPOPT iterations", "iterations", "summed over the solves"),
        ("solve time", "wall_time_s", "s"),
    ])  # fmt: skip
    alternative = ""
    if c.get(f"{e}/alternative") is not None:
        alt = c.quantities(
            f"{e}/alternative", [("j1", "j1", "", ".6f"), ("j2", "j2", "", ".6f"), ("cost", "cost", "")]
        )
        alternative = f"<h3>The other sign pairing (fits about as well)</h3>{_table(alt)}"
    checks = _crosscheck_rows(c, e)
    return f'<section id="estimate"><h2>2. Estimate</h2>{_table(rows)}{alternative}{checks}</section>'


def _crosscheck_rows(c: _Cells, e: str) -> str:
    """The cross-check, hinge quality, joint position and fusion tables, when the estimate holds them."""
    parts = []
    if c.get(f"{e}/crosscheck") is not None:
        rows = c.quantities(f"{e}/crosscheck", [
            ("result", "message", "", _TEXT),
            ("agrees with the estimate", "agrees", "", _MARK),
            ("angle to the estimate, j1", "j1_angle_deg", "deg"),
            ("angle to the estimate, j2", "j2_angle_deg", "deg"),
            ("combined std, j1", "j1_combined_std_deg", "deg (estimate and cross-check)"),
            ("combined std, j2", "j2_combined_std_deg", "deg"),
        ])  # fmt: skip
        parts.append(f"<h3>Independent cross-check from 6D orientations (VQF)</h3>{_table(rows)}")
    if c.get(f"{e}/hinge_quality") is not None:
        rows = c.quantities(f"{e}/hinge_quality", [
            ("verdict", "message", "", _TEXT),
            ("relative rotation off the axis", "off_axis_percent", "%"),
            ("off-axis rate (RMS)", "off_axis_rms_rad_s", "rad/s"),
            ("gyroscope residual / noise", "gyr_residual_ratio", "about 1 for a hinge"),
            ("accelerometer residual / noise", "acc_residual_ratio", "slow samples"),
        ])  # fmt: skip
        parts.append(f"<h3>How hinge-like is this joint?</h3>{_table(rows)}")
    if c.get(f"{e}/joint_position") is not None:
        rows = c.quantities(f"{e}/joint_position", [
            ("verdict", "verdict", "", _TEXT),
            ("in words", "information/message", "", _TEXT),
            ("joint centre from IMU 1 (o1)", "o1_m", "m, IMU 1 frame", ".4f"),
            ("joint centre from IMU 2 (o2)", "o2_m", "m, IMU 2 frame", ".4f"),
            ("std perpendicular to the axis, o1", "o1_std_m", "m"),
            ("std perpendicular to the axis, o2", "o2_std_m", "m"),
            ("exact accelerometer residual (RMS)", "exact_rms_m_s2", "m/s<sup>2</sup>"),
            ("slow-motion residual (RMS)", "slow_rms_m_s2", "m/s<sup>2</sup>, same axes"),
            ("joint-model axes adopted", "axes_adopted", "", _MARK),
            ("why", "axes_reason", "", _TEXT),
        ])  # fmt: skip
        parts.append(f"<h3>Joint position (exact accelerometer constraint)</h3>{_table(rows)}")
    if c.get(f"{e}/fusion") is not None:
        rows = c.quantities(f"{e}/fusion", [
            ("result", "message", "", _TEXT),
            ("combined axes reported", "applied", "", _MARK),
            ("disagreement, j1 / j2", "disagreement_deg", "deg, constraint estimate vs cross-check"),
            ("unexplained spread (tau), j1 / j2", "heterogeneity_deg", "deg, 0 when the two agree"),
            ("share of the cross-check, j1 / j2", "crosscheck_share", "0 = constraint kept, 1 = cross-check"),
            ("std of the constraint estimate", "constraint_std_deg", "deg (block jackknife, floored)"),
            ("std of the cross-check", "crosscheck_std_deg", "deg (block jackknife, floored)"),
        ])  # fmt: skip
        parts.append(f"<h3>Combination with the cross-check</h3>{_table(rows)}")
    return "".join(parts)


def _truth(c: _Cells) -> str:
    if c.get("truth") is None:
        return ""
    rows = c.quantities("truth", [
        ("true j1 (IMU 1 frame)", "truth_j1", "global sign matched to the estimate", ".6f"),
        ("true j2 (IMU 2 frame)", "truth_j2", "", ".6f"),
        ("error of j1", "j1_error_deg", "deg, sign-agnostic"),
        ("error of j2", "j2_error_deg", "deg"),
        ("sign pairing right", "sign_pairing_matches", "", _MARK),
    ])  # fmt: skip
    verdict = c.get("estimate/identifiability")
    note = {
        "not_identifiable": "The data do not determine the axes (see the verdict), so these errors say "
        "nothing about the method: any axis fits this motion equally well.",
        "up_to_sign": "The data do not resolve the sign pairing (see the verdict): a right pairing here is "
        "luck, not evidence.",
    }.get(verdict, "")
    note = f'<p class="note"><b>Note:</b> {note}</p>' if note else ""
    return f'<section id="truth"><h2>Comparison with the truth</h2>{_table(rows)}{note}</section>'


def _findings(c: _Cells) -> str:
    rows = []
    for k, finding in enumerate(c.get("identifiability/findings", [])):
        key = f"identifiability/findings/{k}"
        advice = _esc(finding["advice"]) if finding.get("advice") else ""
        rows.append(
            f"<tr>{c.mark(f'{key}/ok')}{c.text(f'{key}/code')}"
            f'<td data-key="{key}/message">{_esc(finding["message"])}</td><td>{advice}</td></tr>'
        )
    return (
        '<section id="findings"><h2>3. Identifiability: findings and advice</h2>'
        "<p>The paper's conditions (docs/theory.md, R1-R4) checked on this motion; <b>!!</b> marks what "
        f"needs attention.</p>{_table(rows, ('', 'check', 'finding', 'advice'))}</section>"
    )


def _fisher(c: _Cells, figures: Mapping[str, bytes]) -> str:
    f = "fisher"
    eigenvalues = range(len(c.get(f"{f}/eigenvalues", [])))
    rows = c.quantities(f, [
        *((f"eigenvalue {k + 1}", f"eigenvalues/{k}", "rad<sup>-2</sup>" if k == 0 else "")
          for k in eigenvalues),
        ("condition number", "condition_number", "largest / smallest eigenvalue"),
        ("D-criterion", "d_criterion", "log det F (larger is better)"),
        ("A-criterion", "a_criterion", "trace F<sup>-1</sup>, rad<sup>2</sup> (smaller is better)"),
        ("E-criterion", "e_criterion", "smallest eigenvalue, rad<sup>-2</sup> (larger is better)"),
        ("Cramer-Rao bound, j1 and j2", "crlb_deg",
         "deg, 1 sigma, white sensor noise only (n/a: singular information)"),
        ("least-informed direction", "least_informed_std_deg", "deg, 1 sigma"),
        ("", "least_informed_in_words", "", _TEXT),
    ])  # fmt: skip
    note = ""
    if c.get("estimate/identifiability") == "not_identifiable":
        note = (
            '<p class="note"><b>Note:</b> the verdict is "not identifiable", so these local bounds do not '
            "describe the uncertainty: the cost is flat along whole directions (see the findings).</p>"
        )
    shares = c.get(f"{f}/window_share", [])
    ranked = sorted((k for k, s in enumerate(shares) if s is not None), key=lambda k: -shares[k])[:5]
    top = [f"<tr>{c.num(f'{f}/window_start_s/{k}', '.1f')}{c.num(f'{f}/window_share/{k}', '.3f')}</tr>"
           for k in ranked]  # fmt: skip
    window = _esc(_format(c.get(f"{f}/window_s"), "g"))
    return (
        '<section id="fisher"><h2>4. Fisher information and Cramer-Rao bounds</h2>'
        "<p>Information of the two axes on the tangent space of the unit spheres (4 x 4; two directions "
        f"per axis), evaluated at the estimate.</p>{_table(rows)}{note}"
        f"{_figure(figures, 'information', 2)}"
        f"<h3>Most informative windows ({window} s each)</h3>"
        f"{_table(top, ('window start (s)', 'share of the information'))}</section>"
    )


def _landscape(c: _Cells, figures: Mapping[str, bytes]) -> str:
    if c.get("landscape") is None:
        return f'<section id="landscape"><h2>5. Error landscape</h2>{_skipped(c, "landscape")}</section>'
    g = "landscape"
    rows = c.quantities(g, [
        ("reading of the map", "verdict_hint", "a hint from a coarse picture, not the verdict", _TEXT),
        ("grid step", "grid_deg", "deg, all four angles"),
        ("samples used", "n_samples", ""),
        ("every n-th sample", "decimate", ""),
        ("flatness", "flatness", ""),
        ("flat below", "flat_threshold", ""),
        ("global minimum e", "global_min/value", "dimensionless, in [0, 1]"),
        ("at theta2", "global_min/theta2_deg", "deg", ".0f"),
        ("at phi2", "global_min/phi2_deg", "deg", ".0f"),
        ("e at the truth", "e_true", "n/a without a truth"),
        ("global minimum from the truth", "truth_offset_deg", "deg"),
    ])  # fmt: skip
    minima = [
        f"<tr><td>{k + 1}</td>{c.num(f'{g}/minima/{k}/value')}{c.num(f'{g}/minima/{k}/prominence')}"
        f"{c.num(f'{g}/minima/{k}/theta2_deg', '.0f')}{c.num(f'{g}/minima/{k}/phi2_deg', '.0f')}"
        f"{c.num(f'{g}/minima/{k}/j1', '.3f')}{c.num(f'{g}/minima/{k}/j2', '.3f')}</tr>"
        for k in range(len(c.get(f"{g}/minima", [])))
    ]
    header = ("#", "e", "prominence", "theta2 (deg)", "phi2 (deg)", "j1", "j2")
    listing = _table(minima, header) if minima else "<p>No distinct minimum (the map is flat).</p>"
    return (
        f'<section id="landscape"><h2>5. Error landscape</h2>{_figure(figures, "landscape", 3)}'
        f"{_table(rows)}<h3>Distinct minima</h3>{listing}</section>"
    )


def _residuals(c: _Cells, figures: Mapping[str, bytes]) -> str:
    r = "residuals"
    rows = c.quantities(r, [
        ("estimator's low-pass", "lowpass_hz", "Hz (n/a: not filtered)"),
        ("gyroscope RMS", "gyro_rms_rad_s", "rad/s, as fitted"),
        ("gyroscope RMS, unfiltered", "gyro_raw_rms_rad_s", "rad/s, bias removed"),
        ("gyroscope largest", "gyro_max_abs_rad_s", "rad/s"),
        ("accelerometer RMS", "acc_rms_m_s2", "m/s<sup>2</sup>, as fitted"),
        ("accelerometer RMS, unfiltered", "acc_raw_rms_m_s2", "m/s<sup>2</sup>"),
        ("accelerometer RMS about the offset", "acc_rms_about_offset_m_s2", "m/s<sup>2</sup>"),
        ("accelerometer largest", "acc_max_abs_m_s2", "m/s<sup>2</sup>"),
        ("accelerometer offset", "acc_offset_m_s2", "m/s<sup>2</sup>"),
    ])  # fmt: skip
    figure = _figure(figures, "residuals", 4)
    return f'<section id="residuals"><h2>6. Residuals</h2>{figure}{_table(rows)}</section>'


def _sensitivity(c: _Cells) -> str:
    s = "sensitivity"
    if c.get(s) is None:
        return f'<section id="sensitivity"><h2>7. Sensitivity</h2>{_skipped(c, "sensitivity")}</section>'
    parts = [f"<p>Gyroscope bias: {_esc(c.get(f'{s}/bias_handling'))}.</p>"]
    b = f"{s}/bootstrap"
    if c.get(b) is not None:
        verdicts = ", ".join(f"{_esc(k)}: {_esc(v)}" for k, v in c.get(f"{b}/verdicts", {}).items())
        rows = c.quantities(b, [
            ("replicates", "n_bootstrap", f"{_esc(c.get(f'{b}/method'))}"),
            ("block length", "block_s", "s"),
            ("failed replicates", "n_failed", "left out"),
            ("not converged", "n_not_converged", "kept"),
            ("RMS deviation of j1", "j1_rms_deg", "deg from the full-data estimate"),
            ("RMS deviation of j2", "j2_rms_deg", "deg"),
            ("5-95 % of j1 deviations", "j1_quantiles_deg", "deg"),
            ("5-95 % of j2 deviations", "j2_quantiles_deg", "deg"),
            ("bootstrap / Cramer-Rao", "ratio_to_crlb",
             "j1, j2; about 1 when white noise explains the spread"),
        ])  # fmt: skip
        rows.append(_row("verdicts of the replicates", "<td></td>", verdicts))
        rows += c.quantities(b, [("time", "wall_time_s", f"s on {_esc(c.get(f'{b}/n_jobs'))} process(es)")])
        parts.append(f"<h3>Block bootstrap</h3>{_table(rows)}")
    elif c.get("skipped/bootstrap") is not None:
        parts.append(f"<h3>Block bootstrap</h3>{_skipped(c, 'bootstrap')}")
    derivatives = c.get(f"{s}/derivatives", [])
    if derivatives:
        rows = [
            f"<tr>{c.text(f'{s}/derivatives/{k}/name')}{c.text(f'{s}/derivatives/{k}/unit')}"
            f"{c.num(f'{s}/derivatives/{k}/j1_deg_per_unit')}{c.num(f'{s}/derivatives/{k}/j2_deg_per_unit')}"
            f"{c.num(f'{s}/derivatives/{k}/nonlinearity', '.1e')}</tr>"
            for k in range(len(derivatives))
        ]
        header = ("perturbation", "unit", "j1 (deg per unit)", "j2 (deg per unit)", "nonlinearity")
        parts.append(
            f"<h3>Derivatives (implicit function theorem at the estimate)</h3>{_table(rows, header)}"
        )
        jacobians = [
            (group, k) for group in ("gyro_bias", "acc_bias") for k in range(len(c.get(f"{s}/{group}", [])))
        ]
        rows = [
            f"<tr>{c.text(f'{s}/{g}/{k}/sensor')}{c.text(f'{s}/{g}/{k}/unit')}"
            f"{c.num(f'{s}/{g}/{k}/worst_deg_per_unit')}{c.num(f'{s}/{g}/{k}/worst_direction', '.2f')}"
            f"{c.num(f'{s}/{g}/{k}/harmless_deg_per_unit')}"
            f"{c.num(f'{s}/{g}/{k}/harmless_direction', '.2f')}</tr>"
            for g, k in jacobians
        ]  # fmt: skip
        header = ("sensor", "unit", "worst (deg per unit)", "worst bias direction", "least (deg per unit)",
                  "least direction")  # fmt: skip
        parts.append(f"<h3>Bias directions (sensor frames)</h3>{_table(rows, header)}")
    else:
        parts.append(
            "<p>No derivatives: the Hessian is not positive definite (the axes are not identified).</p>"
        )
    n = f"{s}/noise"
    if c.get(n) is not None:
        rows = c.quantities(n, [
            ("Cramer-Rao bound", "crlb_deg", "deg, j1 and j2"),
            ("per gyroscope noise", "crlb_per_gyr_noise", "deg per (rad/s)"),
            ("per accelerometer noise", "crlb_per_acc_noise", "deg per (m/s<sup>2</sup>)"),
            ("gyroscope elasticity", "gyr_elasticity", "d log CRLB / d log sigma", ".3f"),
            ("accelerometer elasticity", "acc_elasticity", "", ".3f"),
        ])  # fmt: skip
        parts.append(f"<h3>Cramer-Rao bound against the noise levels</h3>{_table(rows)}")
    return (
        '<section id="sensitivity"><h2>7. Sensitivity</h2><p>How far the axes move under sensor errors '
        f"(biases, a timing offset of IMU 2, the noise level) and under resampling of the data.</p>"
        f"{''.join(parts)}</section>"
    )


_CONTENTS = (
    ("verdict", "Verdict"),
    ("data", "Data"),
    ("estimate", "Estimate"),
    ("findings", "Identifiability: findings and advice"),
    ("fisher", "Fisher information and Cramer-Rao bounds"),
    ("landscape", "Error landscape"),
    ("residuals", "Residuals"),
    ("sensitivity", "Sensitivity"),
)


def render_html(content: Mapping[str, Any], figures: Mapping[str, bytes]) -> str:
    """Render the report page.

    Parameters
    ----------
    content : mapping
        The content of ``report.json`` (:meth:`analysis.report.Report.to_dict`).
    figures : mapping of str to bytes
        PNG images by figure id (see :data:`FIGURE_CAPTIONS`).

    Returns
    -------
    str
        A complete HTML5 document.
    """
    c = _Cells(content)
    meta = content.get("report", {})
    title = _esc(meta.get("title", "Hinge-axis report"))
    version = _esc(meta.get("hingeaxis_version") or "unknown version")
    contents = list(_CONTENTS)
    if content.get("truth") is not None:
        contents.insert(3, ("truth", "Comparison with the truth"))
    toc = "".join(f'<li><a href="#{anchor}">{name}</a></li>' for anchor, name in contents)
    body = "".join(
        [
            _verdict(c),
            _overview(c, figures),
            _estimate(c),
            _truth(c),
            _findings(c),
            _fisher(c, figures),
            _landscape(c, figures),
            _residuals(c, figures),
            _sensitivity(c),
        ]
    )
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>{title}</title><style>{_CSS}</style></head><body><main>"
        f'<h1>{title}</h1><p class="meta">Created {_esc(meta.get("created_utc", ""))} by hingeaxis '
        f"{version}. The same numbers are in report.json; each table cell names its entry there "
        f"(data-key).</p><nav><ol>{toc}</ol></nav>{body}</main></body></html>\n"
    )
