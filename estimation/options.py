"""Options of the hinge-axis estimator: strict frozen dataclasses (a misspelt field raises)."""

from __future__ import annotations

import dataclasses
import difflib
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

import numpy as np

from estimation.exceptions import OptionsError
from estimation.noise import NoiseModel
from estimation.preprocessing import RestDetectionOptions

ROBUST_LOSSES = ("none", "huber", "cauchy")

#: Values of ``EstimationOptions.fusion`` (as in :data:`estimation.fusion.FUSION_MODES`).
FUSION_MODES = ("auto", "always", "never")


def _vector_or_none(owner: str, name: str, value: Any) -> tuple[float, float, float] | None:
    if value is None:
        return None
    try:
        array = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise OptionsError(f"{owner}.{name} must be None or 3 numbers; got {value!r}") from None
    if array.shape != (3,) or not np.all(np.isfinite(array)):
        raise OptionsError(f"{owner}.{name} must be None or 3 finite numbers; got {value!r}")
    return tuple(float(v) for v in array)


@dataclasses.dataclass(frozen=True, kw_only=True)
class EstimationOptions:
    """How :class:`estimation.HingeAxisProblem` weights, cleans and solves a trial.

    Parameters
    ----------
    noise : NoiseModel
        Sensor noise model; every residual weight is one over the variance it implies.
    use_gyroscope : bool, default True
        Include the gyroscope constraint.
    use_accelerometer : bool, default True
        Include the accelerometer constraint (needed to resolve the sign pairing).
    remove_gyro_bias : bool, default True
        Estimate each gyroscope's bias from the rest phases and subtract it.
    gyr1_bias_rad_s, gyr2_bias_rad_s : sequence of 3 floats, optional
        Known gyroscope biases in rad/s; when given they are subtracted instead of estimated. Both or
        neither (one alone raises ``OptionsError``; ``(0, 0, 0)`` for a gyroscope without bias).
    rest_detection : RestDetectionOptions
        Thresholds of the rest detector.
    lowpass_hz : float, "auto" or None, default "auto"
        Zero-phase low-pass of the rates and the specific forces before solving (the response of a
        4th-order Butterworth run forwards and backwards, applied in the frequency domain with the
        decimation: :func:`estimation.spectral.band_limit`). ``"auto"`` picks the cutoff from the data
        (:func:`estimation.spectral.automatic_cutoff_hz`: four times the rate bandwidth, within 3-6 Hz),
        a number sets it in Hz, None turns the filter off. It removes sensor noise and the 5-15 Hz
        resonances of soft mounts without touching calibration motions. Isolated spikes are replaced by
        the mean of their neighbours first (:func:`estimation.preprocessing.despike`), so the filter
        cannot smear them.
    exclude_saturated : bool, default True
        Leave out the samples near a value at a sensor's range limit (a value beyond 2 rad/s or 1.5 g
        that several samples repeat exactly; :mod:`estimation.saturation`), where the constraints do not
        hold; the reasons say which columns and how much time.
    fill_held_samples : bool, default True
        Interpolate the rows where an IMU repeats all six values of the row before while it moves
        (held samples: an IMU slower than the file, or a merge that repeats the last sample;
        :mod:`estimation.held_samples`) from its fresh rows before the fit; the reasons say how many.
    exclude_unfit_ends : bool, default True
        Where the residuals show the hinge model violated, leave out a start or an end of the trial
        whose gyroscope residuals are at least 30 times the trial's typical ones (the IMUs put on or
        taken off; :mod:`estimation.unfit_ends`); ``AxisEstimate.fitted_rows`` says which rows were
        fitted.
    exclude_mount_shift : bool, default True
        Where the residuals show the hinge model violated, after the clock checks (in the re-paired
        samples where one offset was removed; not after a re-pairing in segments), look for a
        row where an IMU turned on its segment (the axis in its frame changes there;
        :mod:`estimation.mount_shift`) and fit only the longer part of the trial;
        ``AxisEstimate.mount_shift`` says where, by how much, and holds both parts' axes, and
        ``AxisEstimate.fitted_rows`` which rows were fitted.
    time_offset_s : "auto", float or None, default "auto"
        Clock offset between the IMUs (:mod:`estimation.time_offset`), s, positive when IMU 2's samples
        lag IMU 1's. ``"auto"``: where the residuals show the hinge model violated, look for an offset
        up to 5 s (a quarter of the trial at most; beyond 0.2 s without axes, then at the axes) and,
        when shifting IMU 2 by whole samples lowers the gyroscope cost to half or less, solve again
        with the shift (``AxisEstimate.time_offset_s`` says what was applied; the warnings of the
        unshifted solve are then not given); then look for an offset that changes during the
        recording and re-pair IMU 2 in segments where that fits clearly better
        (:mod:`estimation.clock_segments`, ``AxisEstimate.time_offset_segments``); otherwise place the
        offset to a fraction of a sample where that lowers the cost to 0.8 or less and the fit leaves
        0.7 of the residual or less (after a whole shift: where both are lower at all;
        :func:`estimation.time_offset.continuous_offset`). A number: shift by
        it without a search (whole samples re-paired, the fraction interpolated).
        None: never shift.
    estimate_model_error : bool, default True
        Estimate a relative gyroscope model error (scale factor, misalignment, non-rigid mounting) from
        the residuals of a first fit and add it to the noise model's ``gyr_relative_error`` when it is
        larger; on data that fit the white-noise model the estimate is about zero.
    robust_loss : {"none", "huber", "cauchy"}, default "none"
        Loss applied to the normalised residuals by iteratively reweighted least squares.
    robust_scale : float, default 3.0
        Scale of the robust loss in standard deviations of the normalised residual.
    max_reweighting_iterations : int, default 8
        Passes that re-evaluate the axis-dependent gyroscope variances (and robust weights) at the
        current estimate and re-solve.
    reweighting_tol_deg : float, default 1e-3
        Stop reweighting when neither axis moves by more than this, degrees.
    j1_hint : sequence of 3 floats, optional
        Global sign convention: the returned j1 satisfies ``j1'j1_hint > 0``. Without a hint the
        component of j1 with the largest magnitude is positive.
    max_std_deg : float, default 10.0
        Identifiability threshold: if the least-informed direction's Cramer-Rao standard deviation
        exceeds this (degrees), the axes are reported ``"not_identifiable"``.
    min_relative_rate_rad_s : float, default 0.1
        The segments count as moving relative to each other (docs/theory.md, R1) only if the peak relative
        rate left after fitting one constant rotation between the gyroscopes exceeds this, rad/s.
    rank_rtol : float, default 1e-6
        Relative eigenvalue tolerance of the numerical ranks (lifted system, information matrix).
    sign_threshold : float, default 25.0
        Least cost difference (in chi-square units, after scaling by the reduced chi-square when that
        exceeds 1) between the two sign pairings for the pairing to count as resolved (25 = a five-sigma
        likelihood-ratio test: a wrong pairing reported as unique costs more than a cautious verdict).
    sign_z_threshold : float, default 5.0
        Least size of that cost difference in units of its spread ``2 sqrt(N_eff)`` under the null of two
        equally good pairings (see :func:`estimation.verdict.decide`).
    grid_points : int, default 400
        Points on the j1 hemisphere of the global grid search (j2 gets twice as many on the sphere); run
        when the lifted system is rank deficient.
    crosscheck : bool, default False
        Also compute the independent orientation-based cross-check and the hinge-quality figures
        (:mod:`estimation.crosscheck`, :mod:`estimation.hinge_quality_check`; VQF sensor fusion, about
        0.1-0.6 s per minute of data) and attach them to the estimate. The command line turns it on.
    fusion : {"auto", "always", "never"}, default "auto"
        Combine the constraint estimate with the orientation cross-check (:mod:`estimation.fusion`: a
        random-effects combination whose uncertainty includes their unexplained disagreement).
        ``"auto"`` does so when the residuals reveal a relative gyroscope model error large enough to
        change the weights, or a reduced chi-square far above one (the joint or the mounts are
        measurably not an exact rigid hinge; the
        cross-check is then computed even with ``crosscheck=False``, about 0.1-0.6 s per minute of
        data), and combines only with evidence that the constraint estimate's uncertainty is
        understated (the two disagree beyond their errors, or its block-jackknife variance exceeds its
        Cramer-Rao variance at the 1 % level); data that fit the hinge model keep the constraint
        estimate untouched. ``"always"``
        combines whenever the cross-check is available, ``"never"`` never. The combination and both
        inputs are reported in ``AxisEstimate.fusion``.
    crosscheck_pairing : bool, default True
        Where the verdict is ``"up_to_sign"`` and an available orientation cross-check resolves the
        sign pairing the other way, report the other pairing's minimum (its axes lying nearer the
        cross-check's) as the estimate and the first one as ``alternative``; the verdict stays
        ``"up_to_sign"`` and a reason says why. A joint that is not an exact hinge on a planar motion
        (a knee flexing in the sagittal plane) separates the two minima by up to about 20 deg, and the
        lower cost was the wrong pairing on 7 of 8 simulated knee trials (docs/estimation.md, "Two
        pairings of a knee").
    axis_wander : bool, default True
        When the residuals show the hinge model violated (the condition under which ``"auto"`` fusion
        runs the cross-check), add the orientation cross-check's hinge residual, the RMS angle between
        the axis as the two sensors see it over the trial, to each axis standard deviation as a
        systematic part (``AxisEstimate.axis_wander_deg``): a sensor moving on its mount changes the
        axis in its frame slowly, an error no block of the trial averages out. The cross-check is then
        computed even with ``fusion="never"``. Data that fit the hinge model are untouched.
    band_check : bool, default True
        Where the axis wander counts in the stds (the sensors move on their mounts; the axes are then
        identified), fit the trial again with half the low-pass cutoff (:mod:`estimation.band_check`);
        where an axis moves by more than three combined standard deviations and more than 1 deg, the
        estimate depends on the band (the sensors' motion on their mounts drives it): its standard
        deviations include the difference, and it becomes
        ``"not_identifiable"`` where they exceed ``max_std_deg`` (``AxisEstimate.band_check``). Needs
        a cutoff of at least 3 Hz; data that fit the hinge model are untouched.
    pairing_check : bool, default True
        Where the clock offset was searched for (``time_offset_s="auto"``) but no re-pairing was
        kept and the orientation cross-check could not check the axes, fit the trial again with
        IMU 2's samples shifted by 20 ms either way, and further in steps of 20 ms (up to 0.2 s)
        while the fit improves, and at the shift where the least gyroscope cost over all axes is
        lowest (:mod:`estimation.pairing_check`); where a shifted fit
        explains the gyroscopes better than the estimate and an axis moves by more than three
        combined standard deviations and more than 1 deg, the estimate depends on the pairing (a clock
        offset the search could not place): its standard deviations include the difference, and it
        becomes ``"not_identifiable"`` where they exceed ``max_std_deg``
        (``AxisEstimate.pairing_check``). Where the best shifted fit leaves half the mean squared
        gyroscope residual or less, IMU 2 is re-paired near its shift instead, where the fit with
        that offset is kept (``AxisEstimate.time_offset_s``); for a ``"not_identifiable"`` estimate
        only that re-pairing counts, where the re-paired fit identifies the axes. Data that fit the
        hinge model are untouched.
    wander_acc_weights : bool, default True
        Where the axis wander was added, let the accelerometer weights allow for it and fit again: a
        sensor tilting on its mount by the wander turns the specific force it measures, and the
        projection on the axis errs by up to ``wander |a|``
        (:func:`estimation.prepared.with_mount_tilt`; ``AxisEstimate.acc_tilt_deg``). Without it, the
        accelerometer's slow gravity error from a soft mount's drift can outweigh a gyroscope the model
        error has down-weighted (simulated foam, ``sequential_tilted``: axes up to 27 deg off with a
        2.5 deg std).
    acc_tilt_deg : float, optional
        A mount tilt the accelerometer weights allow for from the start, degrees RMS (as
        :func:`estimation.prepared.with_mount_tilt` adds it, without its 10 % gate); the axis wander
        then leaves the weights alone. For a known soft mount, or to evaluate an estimate again with
        the weights it was fitted with (``AxisEstimate.acc_tilt_deg``; the analysis layer does,
        :func:`analysis.aligned.aligned_problem`). 0 keeps the weights of rigid mounts and derives
        none. None: from the axis wander (``wander_acc_weights``).
    joint_position : bool, default False
        Also estimate the joint centre (``o1``, ``o2``) with the exact accelerometer constraint and refine
        the axes with it (:meth:`estimation.HingeAxisProblem.joint_position`); the result is attached as
        ``AxisEstimate.joint_position``. When the joint model's axes are better supported
        (:func:`estimation.joint_position.adopt_joint_axes`) they become the estimate's axes
        (``AxisEstimate.axes_source == "joint_position"``); the verdict stays the axis-only one.
    joint_position_max_std_m : float, default 0.01
        Cramer-Rao standard deviation up to which a direction of the joint centre counts as identified
        in the joint-position verdict, m.
    ipopt_options : mapping, optional
        Extra IPOPT options (e.g. ``{"max_iter": 500}``), merged over the silent defaults of
        :data:`estimation.nlp.DEFAULT_IPOPT_OPTIONS`.
    """

    noise: NoiseModel = dataclasses.field(default_factory=NoiseModel)
    use_gyroscope: bool = True
    use_accelerometer: bool = True
    remove_gyro_bias: bool = True
    gyr1_bias_rad_s: tuple[float, float, float] | None = None
    gyr2_bias_rad_s: tuple[float, float, float] | None = None
    rest_detection: RestDetectionOptions = dataclasses.field(default_factory=RestDetectionOptions)
    lowpass_hz: float | str | None = "auto"
    exclude_saturated: bool = True
    fill_held_samples: bool = True
    exclude_unfit_ends: bool = True
    exclude_mount_shift: bool = True
    time_offset_s: float | str | None = "auto"
    estimate_model_error: bool = True
    robust_loss: str = "none"
    robust_scale: float = 3.0
    max_reweighting_iterations: int = 8
    reweighting_tol_deg: float = 1e-3
    j1_hint: tuple[float, float, float] | None = None
    max_std_deg: float = 10.0
    min_relative_rate_rad_s: float = 0.1
    rank_rtol: float = 1e-6
    sign_threshold: float = 25.0
    sign_z_threshold: float = 5.0
    grid_points: int = 400
    crosscheck: bool = False
    fusion: str = "auto"
    crosscheck_pairing: bool = True
    axis_wander: bool = True
    band_check: bool = True
    pairing_check: bool = True
    wander_acc_weights: bool = True
    acc_tilt_deg: float | None = None
    joint_position: bool = False
    joint_position_max_std_m: float = 0.01
    ipopt_options: Mapping[str, Any] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        owner = "EstimationOptions"
        if not isinstance(self.noise, NoiseModel):
            raise OptionsError(f"{owner}.noise must be a NoiseModel; got {type(self.noise).__name__}")
        if not isinstance(self.rest_detection, RestDetectionOptions):
            raise OptionsError(
                f"{owner}.rest_detection must be a RestDetectionOptions; "
                f"got {type(self.rest_detection).__name__}"
            )
        if not (self.lowpass_hz is None or self.lowpass_hz == "auto"):
            if (
                isinstance(self.lowpass_hz, bool)
                or not isinstance(self.lowpass_hz, (int, float))
                or not (np.isfinite(self.lowpass_hz) and self.lowpass_hz > 0)
            ):
                raise OptionsError(
                    f"{owner}.lowpass_hz must be 'auto', None or a cutoff in Hz > 0; got {self.lowpass_hz!r}"
                )
        if not (self.time_offset_s is None or self.time_offset_s == "auto"):
            if (
                isinstance(self.time_offset_s, bool)
                or not isinstance(self.time_offset_s, (int, float))
                or not np.isfinite(self.time_offset_s)
            ):
                raise OptionsError(
                    f"{owner}.time_offset_s must be 'auto', None or an offset in s (IMU 2 lagging "
                    f"positive); got {self.time_offset_s!r}"
                )
        for name in (
            "use_gyroscope",
            "use_accelerometer",
            "remove_gyro_bias",
            "exclude_saturated",
            "fill_held_samples",
            "exclude_unfit_ends",
            "exclude_mount_shift",
            "estimate_model_error",
            "crosscheck",
            "crosscheck_pairing",
            "axis_wander",
            "band_check",
            "pairing_check",
            "wander_acc_weights",
            "joint_position",
        ):
            if not isinstance(getattr(self, name), bool):
                raise OptionsError(f"{owner}.{name} must be True or False; got {getattr(self, name)!r}")
        if self.acc_tilt_deg is not None:
            tilt = self.acc_tilt_deg
            if (
                isinstance(tilt, bool)
                or not isinstance(tilt, (int, float))
                or not (np.isfinite(tilt) and tilt >= 0)
            ):
                raise OptionsError(
                    f"{owner}.acc_tilt_deg must be None or a mount tilt in degrees >= 0; got {tilt!r}"
                )
            object.__setattr__(self, "acc_tilt_deg", float(tilt))
        if not (self.use_gyroscope or self.use_accelerometer):
            raise OptionsError(f"{owner}: use_gyroscope and use_accelerometer cannot both be False")
        for name in ("gyr1_bias_rad_s", "gyr2_bias_rad_s", "j1_hint"):
            object.__setattr__(self, name, _vector_or_none(owner, name, getattr(self, name)))
        if (self.gyr1_bias_rad_s is None) != (self.gyr2_bias_rad_s is None):
            given, missing = (
                ("gyr1_bias_rad_s", "gyr2_bias_rad_s")
                if self.gyr2_bias_rad_s is None
                else ("gyr2_bias_rad_s", "gyr1_bias_rad_s")
            )
            raise OptionsError(
                f"{owner}.{given} is given but {missing} is not: give both known biases, rad/s "
                "((0, 0, 0) for a gyroscope without one), or neither to estimate both from the rest phases"
            )
        if self.j1_hint is not None and np.linalg.norm(self.j1_hint) == 0.0:
            raise OptionsError(f"{owner}.j1_hint must be a non-zero vector; got {self.j1_hint}")
        if self.fusion not in FUSION_MODES:
            raise OptionsError(f"{owner}.fusion must be one of {FUSION_MODES}; got {self.fusion!r}")
        if self.robust_loss not in ROBUST_LOSSES:
            raise OptionsError(
                f"{owner}.robust_loss must be one of {ROBUST_LOSSES}; got {self.robust_loss!r}"
            )
        positive = (
            "robust_scale",
            "reweighting_tol_deg",
            "max_std_deg",
            "rank_rtol",
            "sign_threshold",
            "min_relative_rate_rad_s",
            "sign_z_threshold",
            "joint_position_max_std_m",
        )
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise OptionsError(f"{owner}.{name} must be a finite number > 0; got {value!r}")
        for name, low in (("max_reweighting_iterations", 0), ("grid_points", 20)):
            value = getattr(self, name)
            if not (isinstance(value, int) and not isinstance(value, bool) and value >= low):
                raise OptionsError(f"{owner}.{name} must be an integer >= {low}; got {value!r}")
        if not isinstance(self.ipopt_options, Mapping):
            raise OptionsError(f"{owner}.ipopt_options must be a mapping; got {self.ipopt_options!r}")
        object.__setattr__(self, "ipopt_options", MappingProxyType(dict(self.ipopt_options)))

    def __reduce__(self) -> tuple:
        """Pickle support (the read-only ``ipopt_options`` view itself cannot be pickled)."""
        return (_rebuild_options, (self.to_dict(),))

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> EstimationOptions:
        """Build options from a mapping (e.g. parsed JSON); ``noise`` and ``rest_detection`` may be dicts.

        Parameters
        ----------
        values : Mapping
            Field names of :class:`EstimationOptions` to values, in the fields' units (e.g.
            ``min_relative_rate_rad_s`` in rad/s), as :meth:`to_dict` writes them; omitted fields take
            their defaults. ``noise`` and ``rest_detection`` may be a :class:`NoiseModel` /
            :class:`RestDetectionOptions` or a mapping of their fields.

        Returns
        -------
        EstimationOptions
            Validated like a directly constructed one.

        Raises
        ------
        OptionsError
            For an unknown key, naming the closest valid one.
        """
        values = dict(values)
        known = {f.name for f in dataclasses.fields(cls)}
        for key in values:
            if key not in known:
                close = difflib.get_close_matches(key, sorted(known), n=1)
                hint = f"; did you mean {close[0]!r}?" if close else ""
                raise OptionsError(f"EstimationOptions has no option {key!r}{hint} Valid: {sorted(known)}")
        for key, kind in (("noise", NoiseModel), ("rest_detection", RestDetectionOptions)):
            if isinstance(values.get(key), Mapping):
                sub = dict(values[key])
                sub_known = {f.name for f in dataclasses.fields(kind)}
                unknown = sorted(set(sub) - sub_known)
                if unknown:
                    raise OptionsError(
                        f"{kind.__name__} has no option(s) {unknown}; valid: {sorted(sub_known)}"
                    )
                values[key] = kind(**sub)
        return cls(**values)

    def to_dict(self) -> dict[str, Any]:
        """The options as plain JSON-serialisable values."""
        out: dict[str, Any] = {}
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if dataclasses.is_dataclass(value):
                value = dataclasses.asdict(value)
            elif isinstance(value, Mapping):
                value = dict(value)
            elif isinstance(value, tuple):
                value = list(value)
            out[field.name] = value
        return out


def _rebuild_options(values: dict[str, Any]) -> EstimationOptions:
    return EstimationOptions.from_dict(values)
