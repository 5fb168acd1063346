"""The standard deviation of ``u`` at rest under sensor noise: measured on a run, predicted
on its linear sampled loop (``atbmw simulate --noise-std``)."""

from __future__ import annotations

from typing import NamedTuple

from ..errors import AtbmwError


#: Seconds at the end of a run over which :func:`noise_at_rest` measures ``u``.
REST_WINDOW = 1.0


class NoiseAtRest(NamedTuple):
    """The standard deviation of ``u`` at rest under measurement noise, measured and predicted.

    Attributes
    ----------
    measured : float or None
        ``np.std`` of ``u`` over the run's last :data:`REST_WINDOW` s (its last
        ``round(REST_WINDOW / dt)`` samples); None when ``r`` changes there or the run is
        shorter (``unmeasured`` says which).
    predicted : float or None
        ``noise_to_u_gain * sqrt(noise_std**2 + quantization**2 / 12)``; None without a
        linear sampled loop to predict it from.
    noise_std, quantization : float
        The run's sensor noise and resolution (0: none), output units.
    units : (str, str)
        The units of ``u`` and ``y``.
    notes : tuple of str
        What the prediction leaves out, or why it is missing.
    unmeasured : str, optional
        Why ``measured`` is None.

    Examples
    --------
    >>> n = NoiseAtRest(0.2512, 0.2471, 0.02, 0.005, ("V", "mm"), ("linear sampled loop",))
    >>> n.line()
    'u std at rest (last 1 s, r constant): measured 0.2512 V, predicted 0.2471 V (noise 0.02 mm, quantization 0.005 mm; linear sampled loop)'
    """

    measured: float | None
    predicted: float | None
    noise_std: float
    quantization: float
    units: tuple[str, str]
    notes: tuple[str, ...] = ()
    unmeasured: str | None = None

    def line(self) -> str:
        """The line ``atbmw simulate`` prints."""
        u, y = self.units
        got = (f"not measured ({self.unmeasured})" if self.measured is None
               else f"measured {self.measured:.4g} {u}")
        guess = "not predicted" if self.predicted is None else f"predicted {self.predicted:.4g} {u}"
        quant = f"quantization {self.quantization:g} {y}" if self.quantization else "no quantization"
        head = "u std at rest" + ("" if self.measured is None
                                  else f" (last {REST_WINDOW:g} s, r constant)")
        return (f"{head}: {got}, {guess} (noise {self.noise_std:g} {y}, {quant}; "
                f"{'; '.join(self.notes)})")

    def as_dict(self) -> dict:
        """The run log's ``noise_at_rest`` metadata."""
        return {"measured_u_std": self.measured, "predicted_u_std": self.predicted,
                "noise_std": self.noise_std, "quantization": self.quantization,
                "window_s": REST_WINDOW, "unit": self.units[0], "notes": list(self.notes)}


def noise_at_rest(res, ctrl, plant) -> NoiseAtRest | None:
    """The std of ``u`` at rest of a run with sensor noise (None without noise).

    Measured over the last :data:`REST_WINDOW` s when ``r`` is constant there; predicted
    by :func:`~atbmw_tool.analysis.step_response.noise_to_u_gain` on the linear sampled
    loop at the run's ``dt``, for white noise of variance ``noise_std**2 + q**2/12``: the
    rounding error of quantization step ``q`` taken as uniform and white, which holds when
    the noise dithers it (``noise_std >= q/2``; a note says when it does not). Friction and
    saturation are not in the prediction: a plant with friction is predicted by its linear
    part (hunting and limit cycles are not), and a note says so, as it does when ``u``
    saturates at rest, and when ``u``'s straight-line trend over the window moves more than
    twice the predicted std (not yet at rest: the measured std includes the drift).

    Examples
    --------
    >>> import numpy as np, atbmw_tool as at
    >>> plant = at.StateSpaceModel(A=[[0, 1], [0, -10]], B=[[0], [10]], C=[[1, 0]])
    >>> ctrl = at.design_uie_lqg(plant)
    >>> t = np.arange(3001) * 1e-3
    >>> res = at.simulate(ctrl, plant, t, np.ones_like(t), noise_std=0.01, seed=1)
    >>> n = noise_at_rest(res, ctrl, plant)
    >>> 0.8 < n.measured / n.predicted < 1.2
    True
    """
    import numpy as np

    from ..simulation.loop_inputs import plant_units

    info = res.info
    sigma, q = float(info.get("noise_std") or 0.0), float(info.get("quantization") or 0.0)
    if sigma <= 0:
        return None
    n = int(round(REST_WINDOW / float(info["dt"])))
    r, u = np.asarray(res.r)[-n:], np.asarray(res.u)[-n:]
    unmeasured = (f"the run is shorter than {REST_WINDOW:g} s" if res.t.size <= n else
                  None if np.ptp(r) <= 1e-12 * max(1.0, float(np.abs(r).max()))
                  else f"r changes in the last {REST_WINDOW:g} s")
    still = unmeasured is None
    u_unit = plant_units(plant)[0]
    predicted, notes = _predicted_u_std(ctrl, plant, info, float(np.hypot(sigma, q / 12 ** 0.5)))
    if q and sigma < q / 2:
        notes.append("noise below q/2: the rounding error is not dithered, q^2/12 is rough")
    drift = abs(np.polyfit(res.t[-n:], u, 1)[0]) * REST_WINDOW if still else 0.0
    if predicted and drift > 2 * predicted:
        notes.append(f"u drifts {drift:.2g} {u_unit} over the window (not yet at rest: "
                     f"settling or hunting), which the measured std includes")
    limits = info.get("u_limits")
    if still and limits and np.any((u <= limits[0]) | (u >= limits[1])):
        notes.append("u saturates at rest, which the prediction leaves out")
    return NoiseAtRest(float(np.std(u)) if still else None, predicted, sigma, q,
                       tuple(plant_units(plant)), tuple(notes), unmeasured)


def _predicted_u_std(ctrl, plant, info, sigma):
    """(predicted std of u or None, notes) for white measurement noise of std ``sigma``."""
    from ..analysis.step_response import noise_to_u_gain
    from ..models import StateSpaceModel

    if not isinstance(plant, StateSpaceModel):
        return None, ["no prediction: the plant is not linear"]
    if info.get("mode") == "continuous":
        return None, ["no prediction for --mode continuous: it is the sampled loop's"]
    try:
        gain = noise_to_u_gain(ctrl, plant.linear_part, dt=float(info["dt"]))
    except AtbmwError as exc:
        return None, [f"no prediction: {exc}"]
    notes = ["linear sampled loop"]
    if plant.friction is not None:
        notes.append("friction not included: hunting and limit cycles are not predicted")
    return gain * sigma, notes
