"""Command-line commands of the protocol designer: ``design``, ``check`` and ``simulate --protocol``.

Examples::

    hingeaxis design --target-deg 1 --segment-names "upper arm" "forearm" --joint-name elbow --out elbow
    hingeaxis simulate --protocol elbow/protocol.json --seed 3 --out elbow/trial.csv
    hingeaxis check elbow/trial.csv --protocol elbow/protocol.json

Exit codes: 0 success (design: the target is met; check: the excitation is sufficient), 1 solver
failure, 2 usage or input error (one line ``hingeaxis: error: ...`` on stderr, no traceback), 3 the
request is not met (design: the target cannot be met within the limits, the best achievable protocol
is written anyway, or the Monte Carlo check does not confirm the prediction; check: the recording
lacks excitation, the primitives to add are printed). Exit 3 is an answer, printed on stdout (the
last line of ``design`` says ``Result: ...``), not an error. Files are written before anything is
printed, so a closed stdout cannot lose them.

Wiring into :mod:`design.cli` (the handlers catch their own errors, so they also work alone)::

    from design import cli_design
    # build_parser(), after the other commands:
    cli_design.add_commands(commands, parents=[verbosity])
    # _add_simulate_parser(), before p.set_defaults(...):
    cli_design.add_simulate_protocol_argument(p)
    # _run_simulate(), first line:
    if args.protocol is not None:
        return cli_design.simulate_protocol(args)
"""

from __future__ import annotations

import argparse
import base64
import functools
import html
import io
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from design.checking import check_trial
from design.cli_support import (
    CommandUsageError,
    add_bias_arguments,
    add_unit_arguments,
    check_recording_size,
    check_trial_suffix,
    ensure_writable,
    flag_wording,
    format_vector,
    known_biases,
    non_negative_float,
    non_negative_int,
    one_line,
    positive_float,
    positive_int,
    read_trial_from_args,
    trial_line,
    write_json,
    write_trial_and_truth,
)
from design.confirmation import ConfirmedDesign, design_confirmed
from design.designer import Proposal, propose
from design.evaluation import TARGET_FRACTION, Evaluation
from design.joints import ApproximateHinge
from design.mounting import MOUNT_PRESETS, mount_phrase
from design.primitives import JointNames, Limits
from design.protocol import Protocol, plot_protocol
from design.simulator import SensorModel, random_mounting, simulate
from estimation import (
    EstimationOptions,
    HingeAxisError,
    HingeAxisProblem,
    NoiseModel,
    SolverError,
    truth_path,
)

__all__ = [
    "CHECK_INSUFFICIENT",
    "DESIGN_FILES",
    "DESIGN_NOT_MET",
    "add_commands",
    "add_simulate_protocol_argument",
    "design_page_html",
    "run_check",
    "run_design",
    "simulate_protocol",
]

PROG = "hingeaxis"
EXIT_OK, EXIT_FAILURE, EXIT_USAGE = 0, 1, 2

#: Exit code of ``design`` when the target cannot be met, and of ``check`` when excitation is missing.
DESIGN_NOT_MET = CHECK_INSUFFICIENT = 3

#: Files ``design`` writes into its output directory (``evaluation.json`` only with trials > 0).
DESIGN_FILES = ("protocol.json", "instructions.md", "protocol.html", "design.json", "evaluation.json")


def _say(text: str = "") -> None:
    """Print to stdout (this module and design.cli are the only ones that print)."""
    print(text, flush=True)  # noqa: T201


def _error(message: str) -> None:
    print(f"{PROG}: error: {message}", file=sys.stderr)  # noqa: T201


def _guarded(handler: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
    """Turn the library's errors into one line on stderr and an exit code (1 solver, 2 input)."""

    @functools.wraps(handler)
    def run(args: argparse.Namespace) -> int:
        command = getattr(args, "command", None)
        try:
            return handler(args)
        except BrokenPipeError:
            raise  # stdout closed (| head): design.cli ends quietly
        except SolverError as exc:
            _error(f"solver failed: {one_line(exc, command)}")
            return EXIT_FAILURE
        except (HingeAxisError, OSError) as exc:
            _error(one_line(exc, command))
            return EXIT_USAGE

    return run


def _quantile(text: str) -> float:
    value = positive_float(text)
    if value > 1.0:
        raise argparse.ArgumentTypeError(f"expected a quantile in (0, 1]; got {text!r}")
    return value


# --------------------------------------------------------------------------------------------------
# parsers


def add_commands(
    subparsers: argparse._SubParsersAction, parents: Sequence[argparse.ArgumentParser] = ()
) -> None:
    """Add the ``design`` and ``check`` commands to the ``hingeaxis`` subparsers.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What ``parser.add_subparsers()`` returned.
    parents : sequence of ArgumentParser
        Parents of each command (``design.cli`` passes its ``-v`` parser).
    """
    _add_design_parser(subparsers, list(parents))
    _add_check_parser(subparsers, list(parents))


def add_simulate_protocol_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--protocol FILE`` to the ``simulate`` parser (handled by :func:`simulate_protocol`)."""
    parser.add_argument(
        "--protocol", type=Path, metavar="JSON",
        help="simulate one recording of a protocol file (from 'hingeaxis design') instead of a MOTION",
    )  # fmt: skip


def _add_design_parser(commands: argparse._SubParsersAction, parents: list[argparse.ArgumentParser]) -> None:
    p = commands.add_parser(
        "design",
        parents=parents,
        help="design the shortest calibration protocol that meets an accuracy target",
        description=(
            "Search motion protocols that identify the hinge axes uniquely (docs/theory.md, R2-R4, with rest "
            "for the gyroscope bias) for the shortest one whose predicted Cramer-Rao standard deviation over "
            "random sensor mountings is within the target, then check it by Monte Carlo. Writes "
            "DIR/protocol.json, DIR/instructions.md, DIR/protocol.html (instructions, expected signals, "
            "predicted and simulated accuracy; self-contained), DIR/design.json (every candidate) and "
            "DIR/evaluation.json, then prints the prediction, the Monte Carlo check and, last, the result "
            "('Result: ...'). Exit 3 if the target cannot be met (the best achievable protocol is written) "
            "or the Monte Carlo check does not confirm the prediction. The search and the check show their "
            "progress on stderr (-q hides it). See docs/design.md."
        ),
    )
    target = p.add_argument_group("target and limits")
    target.add_argument("--target-deg", type=positive_float, default=1.0, metavar="DEG",
                        help="largest Cramer-Rao std of each axis, degrees (1)")  # fmt: skip
    target.add_argument("--max-rate-rad-s", type=positive_float, default=2.0, metavar="W",
                        help="largest angular rate of either segment, rad/s (2)")  # fmt: skip
    target.add_argument("--max-acc-m-s2", type=positive_float, default=2.0, metavar="A",
                        help="largest sensor acceleration at the lever arm, m/s^2 (2)")  # fmt: skip
    target.add_argument("--lever-arm-m", type=positive_float, default=0.15, metavar="L",
                        help="sensor distance from the joint of that limit, m (0.15)")  # fmt: skip
    target.add_argument("--max-duration-s", type=positive_float, default=300.0, metavar="T",
                        help="longest protocol considered, s (300)")  # fmt: skip
    target.add_argument("--quantile", type=_quantile, metavar="Q",
                        help="judge this quantile over the mountings instead of the worst case")  # fmt: skip
    target.add_argument("--mount", choices=tuple(MOUNT_PRESETS), default="rigid",
                        help="how the IMUs will be attached: rigid, foam or skin (rigid); on soft "
                        "mounts the predictions include the axis wander")  # fmt: skip
    search = p.add_argument_group("search and evaluation")
    search.add_argument("--mountings", type=positive_int, default=8, metavar="N",
                        help="random sensor mountings per prediction (8)")  # fmt: skip
    search.add_argument("--evaluate-trials", type=non_negative_int, default=100, metavar="N",
                        help="Monte Carlo trials of the result; 0 skips the evaluation (100)")  # fmt: skip
    search.add_argument("--confirm-rounds", type=positive_int, default=3, metavar="N",
                        help="proposals at most: where the Monte Carlo check does not confirm one, "
                             "design again for a predicted std tightened by the shortfall (3; 1 checks "
                             "once)")  # fmt: skip
    search.add_argument("--seed", type=non_negative_int, default=0, metavar="S",
                        help="seed of the predictions; the evaluation uses S + 1 (0)")  # fmt: skip
    search.add_argument("--jobs", type=positive_int, default=1, metavar="N",
                        help="worker processes for predictions and evaluation (1; worth it on foam and "
                             "skin mounts, whose predictions run the sensor fusion)")  # fmt: skip
    words = p.add_argument_group("instructions")
    words.add_argument("--segment-names", nargs=2, metavar=("SEGMENT1", "SEGMENT2"),
                       help='names of the two segments, e.g. "upper arm" "forearm"')  # fmt: skip
    words.add_argument("--joint-name", metavar="NAME", help="name of the joint, e.g. elbow")
    out = p.add_argument_group("output")
    out.add_argument("--out", type=Path, metavar="DIR", required=True, help="output directory")
    out.add_argument("--overwrite", action="store_true", help="replace existing files in DIR")
    p.set_defaults(run=run_design)


def _add_check_parser(commands: argparse._SubParsersAction, parents: list[argparse.ArgumentParser]) -> None:
    p = commands.add_parser(
        "check",
        parents=parents,
        help="check whether a recording holds the excitation the hinge axes need",
        description=(
            "Solve a trial and say whether its motion identifies the hinge axes (verdict and findings); "
            "if not, print exactly which motion primitive to add, with an instruction. With --protocol, "
            "also compare the recording with the protocol it should follow. Exit 0 if sufficient, 3 if "
            "not, 2 on errors."
        ),
    )
    p.add_argument("file", type=Path, metavar="FILE", help="the trial: NAME.csv or NAME.npz")
    p.add_argument("--protocol", type=Path, metavar="JSON", help="the protocol file the recording follows")
    p.add_argument("--target-deg", type=positive_float, metavar="DEG",
                   help="also require both Cramer-Rao std within this, degrees")  # fmt: skip
    p.add_argument("--json", type=Path, metavar="OUT", help="write the check result as JSON to OUT")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --json file")
    data = p.add_argument_group("reading the file (as for 'hingeaxis solve')")
    add_unit_arguments(data)
    data.add_argument("--sampling-rate-hz", type=positive_float, metavar="F",
                      help="CSV: sampling rate, Hz (required without a t column; else inferred)")  # fmt: skip
    data.add_argument("--column-map", metavar="JSON_OR_FILE",
                      help="CSV: hingeaxis names to the file's, inline JSON or a JSON file")  # fmt: skip
    data.add_argument("--fill-gaps-s", type=positive_float, metavar="T",
                      help="interpolate the samples missing in gaps of up to T s")  # fmt: skip
    data.add_argument("--no-unit-check", action="store_true",
                      help="skip the checks that reject data looking like deg/s or g")  # fmt: skip
    est = p.add_argument_group("estimation")
    est.add_argument("--gyr-noise-rad-s", type=positive_float, metavar="F",
                     help="gyroscope noise std per sample and axis, rad/s")  # fmt: skip
    est.add_argument("--acc-noise-m-s2", type=positive_float, metavar="F",
                     help="accelerometer noise std per sample and axis, m/s^2")  # fmt: skip
    est.add_argument("--gyr-bias-std-rad-s", type=non_negative_float, metavar="F",
                     help="std per axis of a gyroscope bias left in the data when no rest phase is "
                     "found, rad/s")  # fmt: skip
    add_bias_arguments(est)
    p.set_defaults(run=run_check)


# --------------------------------------------------------------------------------------------------
# files


def _read_protocol(path: Path) -> Protocol:
    if not path.is_file():
        raise FileNotFoundError(2, "No such file or directory", str(path))
    try:
        return Protocol.from_json(path.read_text(encoding="utf-8"))
    except HingeAxisError as exc:
        raise HingeAxisError(f"{path}: {one_line(exc)}") from None


def _write_text(path: Path, text: str, overwrite: bool) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with open(path, "w" if overwrite else "x", encoding="utf-8") as handle:
            handle.write(text)
    except FileExistsError:
        raise FileExistsError(f"{path} already exists; pass --overwrite to replace it") from None
    return path


def _figure_png(protocol: Protocol) -> bytes:
    """The expected signals (:func:`plot_protocol`) as PNG bytes (no window, no global figure)."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=(9.0, 7.0), layout="constrained")
    axes = figure.subplots(3, 1, sharex=True)
    plot_protocol(protocol, ax=list(axes))
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=96)
    return buffer.getvalue()


_CSS = (
    "body{font-family:system-ui,sans-serif;max-width:60rem;margin:2rem auto;padding:0 1rem;color:#222}"
    "table{border-collapse:collapse;margin:0.5rem 0}td,th{border:1px solid #ccc;padding:0.2rem 0.5rem;"
    "text-align:left}pre{background:#f5f5f5;padding:0.6rem;overflow-x:auto}img{max-width:100%}"
    ".bad{color:#a00}.good{color:#070}"
)


def _std_text(std: tuple[float | None, float | None]) -> str:
    a, b = std
    return "n/a" if a is None or b is None else f"j1 {a:.3g} deg, j2 {b:.3g} deg"


def design_page_html(
    proposal: Proposal,
    evaluation: Evaluation | None = None,
    png: bytes | None = None,
    *,
    confirmed: ConfirmedDesign | None = None,
) -> str:
    """A self-contained HTML page: the answer, instructions, expected signals, accuracy, candidates.

    Parameters
    ----------
    proposal : Proposal
    evaluation : Evaluation, optional
        The Monte Carlo check of the proposal.
    png : bytes, optional
        The figure; drawn with :func:`plot_protocol` when omitted.
    confirmed : ConfirmedDesign, optional
        The rounds of :func:`design.confirmation.design_confirmed` that led to the proposal (their
        ``target_deg`` is the accuracy asked for; the proposal's own target otherwise).
    """
    p = proposal.protocol
    e = html.escape
    png = _figure_png(p) if png is None else png
    steps = p.instructions().split("\n")
    lim = p.limits
    met = design_met(proposal, evaluation)
    verdict = "good" if met else "bad"
    q = proposal.settings.quantile
    message = proposal.message[:1].upper() + proposal.message[1:]
    over = "worst case" if q is None else f"{q:g} quantile"
    outcome = _outcome(proposal, evaluation, True, confirmed=confirmed)
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>Calibration protocol: {e(p.name)}</title><style>{_CSS}</style></head><body>",
        f"<h1>Calibration protocol for the {e(p.names.joint)} ({p.duration_s:.1f} s)</h1>",
        f'<p class="{verdict}"><b>{e(outcome)}</b> {e(message)}.</p>',
        f"<p>Limits: angular rate {lim.max_rate_rad_s:g} rad/s, sensor acceleration {lim.max_acc_m_s2:g} "
        f"m/s<sup>2</sup> at {lim.lever_arm_m:g} m from the {e(p.names.joint)}.</p>",
        "<h2>Instructions</h2>",
        f"<p>{e(steps[0])}</p><ol>",
        *(f"<li>{e(line.split('. ', 1)[1])}</li>" for line in steps[1:-1]),
        f"</ol><p>{e(steps[-1])}</p>",
        "<h2>Expected signals</h2>",
        f'<img alt="expected angles, rates and accelerations" src="data:image/png;base64,'
        f'{base64.b64encode(png).decode("ascii")}">',
        "<h2>Predicted accuracy</h2>",
        f"<p>{'Cramer-Rao' if proposal.settings.rigid else 'Cramer-Rao and axis-wander'} standard "
        f"deviation over {proposal.settings.n_mountings} random sensor mountings"
        f"{proposal.settings.mount_words} "
        f"({over}): {_std_text(proposal.predicted_std_deg)}; verdict unique for "
        f"{proposal.verdicts.count('unique')} of {len(proposal.verdicts)} mountings.</p>",
    ]
    if proposal.minimality:
        parts.append("<p>Leaving out any one step breaks a requirement:</p><ul>")
        for c in proposal.minimality:
            why = "; ".join(c.reasons) or "nothing breaks"
            parts.append(f"<li>step {c.index + 1} ({e(c.step)}): {e(why)}</li>")
        parts.append("</ul>")
    parts.append("<h2>Monte Carlo evaluation</h2>")
    if evaluation is None:
        parts.append("<p>Not evaluated.</p>")
    else:
        parts.append(f"<pre>{e(evaluation.summary())}</pre>")
    if confirmed is not None and len(confirmed.rounds) > 1:
        parts.append(f"<pre>{e(confirmed.summary())}</pre>")
    parts.append("<h2>Candidates tried</h2><pre>")
    parts.append(e(proposal.summary().split("  candidates:\n", 1)[-1]))
    parts.append("</pre></body></html>")
    return "\n".join(parts) + "\n"


# --------------------------------------------------------------------------------------------------
# what is known when: the prediction first, then the Monte Carlo check


def design_met(proposal: Proposal, evaluation: Evaluation | None) -> bool:
    """The design meets its target: predicted to, and (when evaluated) confirmed by Monte Carlo."""
    return proposal.feasible and (evaluation is None or bool(evaluation.target_met))


def _headline(proposal: Proposal, evaluated: bool) -> str:
    """First line of the proposal: what the prediction says (the Monte Carlo check is not in it yet)."""
    p = proposal.protocol
    if not proposal.feasible:
        said = "predicted NOT to meet the target (the best achievable within the limits)"
    elif evaluated:
        said = "predicted to meet the target; the Monte Carlo check below decides"
    else:
        said = "predicted to meet the target (not checked by Monte Carlo)"
    return f"Proposed protocol ({p.duration_s:.1f} s, {proposal.structure}): {said}"


def _outcome(
    proposal: Proposal,
    evaluation: Evaluation | None,
    page: bool = False,
    *,
    confirmed: ConfirmedDesign | None = None,
) -> str:
    """The final answer: the prediction and, when run, the Monte Carlo check (``Result: ...``).

    ``confirmed``: the rounds that led to the proposal; their ``target_deg`` is the accuracy asked for
    (after a redesign, :mod:`design.confirmation`, the proposal was made for a tighter predicted std).
    """
    asked = proposal.settings.target_deg if confirmed is None else confirmed.target_deg
    target = f"{asked:g} deg"
    protocol = f"the protocol ({proposal.protocol.duration_s:.1f} s)"
    if confirmed is not None and confirmed.chosen > 0:
        earlier = "the first proposal" if confirmed.chosen == 1 else "the earlier proposals"
        protocol += (
            f", designed for a predicted std of {confirmed.rounds[confirmed.chosen].design_std_deg:.3g} deg "
            f"after the Monte Carlo check did not confirm {earlier},"
        )
    checked = ""
    if evaluation is not None and evaluation.fraction_within_target is not None:
        share = f"{100.0 * evaluation.fraction_within_target:.1f} %"
        checked = f"{share} of {evaluation.n_trials} simulated recordings within it"
    if not proposal.feasible:
        text = (
            f"the target of {target} is NOT met: no protocol within the limits and --max-duration-s is "
            f"predicted to meet it; the best achievable one is written"
            + (f" (its Monte Carlo check: {checked})" if checked else "")
            + ("" if page else " (why, and what to change, is said above)")
        )
    elif evaluation is None:
        text = f"{protocol} is predicted to meet the target of {target}; not checked by Monte Carlo"
        if not page:
            text += " (--evaluate-trials 0)"
    elif evaluation.target_met:
        text = (
            f"{protocol} meets the target of {target}: predicted, and confirmed by the Monte Carlo check "
            f"({checked}, every verdict unique)"
        )
    else:
        needs = f"{100.0 * TARGET_FRACTION:g} % and every verdict unique needed"
        fix = (
            "allow more --confirm-rounds, design with more --mountings, or relax the target"
            if proposal.settings.rigid
            else "mount the IMUs more rigidly (on soft mounts the axis wander does not average out over "
            "a longer protocol), or relax the target"
        )
        text = (
            f"{protocol} does NOT meet the target of {target}: it is predicted to, but the Monte Carlo "
            f"check does not confirm it ({checked}; {needs}); {fix}"
        )
    return text[:1].upper() + text[1:] + "." if page else f"Result: {text}."


# --------------------------------------------------------------------------------------------------
# handlers


def _joint_names(args: argparse.Namespace) -> JointNames:
    default = JointNames()
    segment1, segment2 = args.segment_names if args.segment_names else (default.segment1, default.segment2)
    return JointNames(segment1, segment2, args.joint_name or default.joint)


@_guarded
def run_design(args: argparse.Namespace) -> int:
    """Handle ``hingeaxis design`` (arguments from :func:`add_commands`); returns the exit code."""
    out: Path = args.out
    if out.exists() and not out.is_dir():
        raise CommandUsageError(f"--out {out} is a file; name a directory for the protocol")
    names = DESIGN_FILES if args.evaluate_trials > 0 else DESIGN_FILES[:-1]
    paths = {name: out / name for name in names}
    ensure_writable(paths.values(), args.overwrite)
    limits = Limits(args.max_rate_rad_s, args.max_acc_m_s2, args.lever_arm_m)
    joint = _joint_names(args)
    design_options = dict(
        joint=joint,
        quantile=args.quantile,
        n_mountings=args.mountings,
        seed=args.seed,
        max_duration_s=args.max_duration_s,
        n_jobs=args.jobs,
        mount=args.mount,
    )
    evaluation, confirmed = None, None
    if args.evaluate_trials > 0:
        confirmed = design_confirmed(
            args.target_deg,
            limits,
            n_trials=args.evaluate_trials,
            max_rounds=args.confirm_rounds,
            **design_options,
        )
        proposal, evaluation = confirmed.proposal, confirmed.evaluation
    else:
        proposal = propose(args.target_deg, limits, **design_options)
    protocol = proposal.protocol
    design = proposal.to_dict()
    if confirmed is not None:
        design["confirmation"] = confirmed.to_dict()
    written = [
        _write_text(paths["protocol.json"], protocol.to_json() + "\n", args.overwrite),
        _write_text(paths["instructions.md"], protocol.to_markdown(), args.overwrite),
        write_json(design, paths["design.json"], args.overwrite),
    ]
    if evaluation is not None:
        written.append(write_json(evaluation.to_dict(), paths["evaluation.json"], args.overwrite))
    html_text = design_page_html(proposal, evaluation, confirmed=confirmed)
    written.append(_write_text(paths["protocol.html"], html_text, args.overwrite))
    # stdout, once the files are written: the request, the prediction, the check, the files, the result
    _say(
        f"Protocol design for the {joint.joint}: target {args.target_deg:g} deg, limits "
        f"{limits.max_rate_rad_s:g} rad/s and {limits.max_acc_m_s2:g} m/s^2 at {limits.lever_arm_m:g} m, "
        f"{args.mountings} mountings per prediction"
        f"{', ' + mount_phrase((args.mount, args.mount)) if args.mount != 'rigid' else ''}"
    )
    summary = proposal.summary().split("\n", 1)
    _say(_headline(proposal, evaluation is not None))
    _say(flag_wording(summary[1] if len(summary) > 1 else "", "design"))
    if evaluation is not None:
        _say()
        _say(evaluation.summary())
    if confirmed is not None and len(confirmed.rounds) > 1:
        _say()
        _say(confirmed.summary())
    _say()
    for path in written:
        _say(f"wrote {path}")
    _say(_outcome(proposal, evaluation, confirmed=confirmed))
    return EXIT_OK if design_met(proposal, evaluation) else DESIGN_NOT_MET


@_guarded
def simulate_protocol(args: argparse.Namespace) -> int:
    """Handle ``hingeaxis simulate --protocol FILE --out TRIAL [--seed S] [--noise-free] [--overwrite]``.

    Needs ``args.protocol`` (Path), ``args.out`` (Path or None), ``args.seed`` (int),
    ``args.overwrite`` (bool); reads ``args.noise_free``, ``args.mount`` and ``args.approximate_hinge``
    (if those attributes exist) and rejects a ``args.motion``, ``args.list``, ``args.duration_s`` or
    ``args.rest_s`` that is set. The mountings (lever arms at the protocol's ``Limits.lever_arm_m``),
    heading, biases and noise are drawn from the seed; the sensors are ``SensorModel.typical_mems()``.
    Writes the trial (CSV or NPZ by suffix) and its truth sidecar ``NAME.truth.json``; a protocol longer
    than the simulator's limit (:data:`design.simulator.MAX_SIMULATION_SAMPLES`) is refused before
    anything is built.
    """
    for name, flag in (("motion", "MOTION"), ("list", "--list"), ("duration_s", "--duration-s"),
                       ("rest_s", "--rest-s")):  # fmt: skip
        if getattr(args, name, None):
            raise CommandUsageError(f"simulate --protocol takes no {flag} (the protocol fixes the motion)")
    if args.out is None:
        raise CommandUsageError("simulate --protocol needs --out FILE (NAME.csv or NAME.npz)")
    check_trial_suffix("--out", args.out)
    sidecar = truth_path(args.out)
    ensure_writable([args.out, sidecar], args.overwrite)
    protocol = _read_protocol(args.protocol)
    sensor = SensorModel.typical_mems()
    mount = getattr(args, "mount", "rigid")
    joint = ApproximateHinge() if getattr(args, "approximate_hinge", False) else None
    check_recording_size(
        protocol.duration_s,
        sensor.sampling_rate_hz,
        args.out,
        f"shorten the steps of {args.protocol}",
        mount=mount,
        joint=joint,
    )
    seed = int(args.seed)
    noise_free = bool(getattr(args, "noise_free", False))
    # the mountings from the streams simulate() itself would use, at the protocol's lever arm
    rng1, rng2 = (np.random.default_rng(c) for c in np.random.SeedSequence(seed).spawn(2))
    lever = protocol.limits.lever_arm_m
    simulation = simulate(
        protocol.to_motion(seed=seed),
        mounting1=random_mounting(rng1, segment=1, lever_arm_m=lever),
        mounting2=random_mounting(rng2, segment=2, lever_arm_m=lever),
        sensor=sensor,
        seed=seed,
        noise_free=noise_free,
        mount=mount,
        joint=joint,
    )
    trial, truth = simulation.trial, simulation.truth
    written, truth_file = write_trial_and_truth(trial, truth, args.out, args.overwrite)
    _say(
        f"wrote {written}: protocol {protocol.name!r} ({protocol.duration_s:.1f} s, "
        f"{len(protocol.primitives)} steps), seed {seed}, {trial.n_samples} samples at "
        f"{trial.sampling_rate_hz:g} Hz"
    )
    sensors = "typical MEMS (white noise, random constant biases)"
    if noise_free:
        sensors = "ideal (noise-free, no bias)"
    mount = getattr(args, "mount", "rigid")
    if mount != "rigid":
        sensors += f"; {mount_phrase((mount, mount))}"
    if getattr(args, "approximate_hinge", False):
        sensors += "; an approximate (knee-like) hinge"
    _say(f"  sensors: {sensors}")
    _say(f"wrote {truth_file}: j1 {format_vector(truth.j1)}, j2 {format_vector(truth.j2)} (matched signs)")
    return EXIT_OK


@_guarded
def run_check(args: argparse.Namespace) -> int:
    """Handle ``hingeaxis check FILE`` (arguments from :func:`add_commands`); 0 sufficient, 3 not."""
    if args.json is not None:
        ensure_writable([args.json], args.overwrite)
    protocol = None if args.protocol is None else _read_protocol(args.protocol)
    trial = read_trial_from_args(args)
    given = {
        "gyr_noise_rad_s": args.gyr_noise_rad_s,
        "acc_noise_m_s2": args.acc_noise_m_s2,
        "gyr_bias_rad_s": args.gyr_bias_std_rad_s,
    }
    noise = NoiseModel(**{k: v for k, v in given.items() if v is not None})
    problem = HingeAxisProblem(EstimationOptions(noise=noise, **known_biases(args)))
    result = check_trial(trial, protocol, problem=problem, target_deg=args.target_deg)
    written = None if args.json is None else write_json(result.to_dict(), args.json, args.overwrite)
    _say(trial_line(args.file, trial))
    _say(flag_wording(result.summary(), "check"))
    if written is not None:
        _say(f"wrote {written}")
    return EXIT_OK if result.sufficient else CHECK_INSUFFICIENT
