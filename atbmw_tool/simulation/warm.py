"""Compile the simulation kernels, or load them from numba's cache, before they are needed.

A first run compiles the kernel it needs (2-3 s of CPU for the LTI loop); later runs load
it from the cache (:mod:`.kernel` says where it lives). Two ways to keep that off the
user's clock:

* :func:`precompile` runs compiled kernels once on a tiny loop, through the public
  functions a real run uses, so the cached signatures are those of real runs. The set-up
  calls it for :data:`FIRST_COMMANDS` (``make`` runs ``python -m atbmw_tool.simulation.warm``
  right after installing): the kernels of ``make paper`` and of the README's commands. The
  others compile on their first use and are cached then.
* :func:`start_lti_kernel` does the same for the LTI loop in a daemon thread: ``atbmw
  simulate`` starts it first, so that loading (or compiling) the kernel overlaps with
  reading the specs and building the reference. A failure there is left to the real run.

Examples
--------
>>> from atbmw_tool.simulation.warm import precompile
>>> sorted(precompile(("lti",)))
['lti']
"""

from __future__ import annotations

import threading

import numpy as np

__all__ = ["FIRST_COMMANDS", "KERNELS", "LATER", "precompile", "start_lti_kernel"]

#: What :func:`precompile` warms: the sampled LTI loop, the pneumatic loop, the exactly
#: discretized continuous loop, the many-plant batch, the controller replay, and the loop
#: and the batch of a plant with friction.
KERNELS = ("lti", "pneumatic", "continuous", "batch", "replay", "friction", "friction_batch")
#: What the set-up warms: every signature that ``make paper`` and the README's commands
#: compile (the paper's Table IV and wind-tunnel runs, its pneumatic case and its sweep).
#: Measured by running both into an empty ``NUMBA_CACHE_DIR``: they write exactly the cache
#: entries of these three; the slow suite's README test checks it on every CI run.
FIRST_COMMANDS = ("lti", "pneumatic", "batch")
#: The others, which compile on their first use: ``make test`` warms them before its tests
#: (``python -m atbmw_tool.simulation.warm later``), so that no test pays for a compilation.
LATER = tuple(k for k in KERNELS if k not in FIRST_COMMANDS)


def _tiny_loop():
    from ..synthesis.pid import PidController
    from ..models import StateSpaceModel

    plant = StateSpaceModel(A=[[-1.0]], B=[[1.0]], C=[[1.0]])
    ctrl = PidController(K_P=1.0, K_I=1.0, K_D=0.0, N=10.0)
    t = np.arange(5) * 1e-3
    return ctrl, plant, t, np.ones(t.size)


def _warm(kind: str) -> None:
    from ..models import StateSpaceModel
    from . import engine

    ctrl, plant, t, r = _tiny_loop()
    if kind == "lti":
        engine.simulate(ctrl, plant, t, r)
    elif kind == "continuous":
        engine.simulate(ctrl, plant, t, r, options=engine.SimulationOptions(mode="continuous"))
    elif kind == "batch":
        engine.simulate_batch(ctrl, [plant, plant], t, r, reference_output=np.zeros(t.size))
    elif kind == "pneumatic":
        from .pneumatic import PneumaticCylinder

        engine.simulate(ctrl, PneumaticCylinder(), t, np.full(t.size, 100.0))
    elif kind in ("friction", "friction_batch"):
        from ..friction import Friction

        rough = StateSpaceModel(A=[[0.0, 1.0], [0.0, -10.0]], B=[[0.0], [10.0]], C=[[1.0, 0.0]],
                                friction=Friction(coulomb=0.1, smoothing=1.0))
        if kind == "friction":
            engine.simulate(ctrl, rough, t, r)
        else:
            engine.simulate_batch(ctrl, [rough, rough], t, r, reference_output=np.zeros(t.size))
    elif kind == "replay":
        from ..deploy.realization import discrete_controller
        from ..deploy.replay import run_controller

        run_controller(discrete_controller(ctrl), r, np.zeros(t.size))
    else:
        raise ValueError(f"unknown kernel {kind!r}; choose from {', '.join(KERNELS)}")


def precompile(kernels=KERNELS) -> list[str]:
    """Run each kernel of ``kernels`` once on a tiny loop; return their names.

    Compiles what the cache lacks and writes it there; a warm cache is only loaded.
    """
    for kind in kernels:
        _warm(kind)
    return list(kernels)


def start_lti_kernel() -> threading.Thread:
    """Warm the sampled LTI kernel in a daemon thread (returned, already started)."""

    def work():
        try:
            _warm("lti")
        except Exception:  # noqa: BLE001 - the real run reports whatever is wrong
            pass

    thread = threading.Thread(target=work, name="atbmw-kernel-warm", daemon=True)
    thread.start()
    return thread


if __name__ == "__main__":
    import sys
    import time

    t0 = time.perf_counter()
    asked = tuple(sys.argv[1:]) or FIRST_COMMANDS
    done = precompile(LATER if asked == ("later",) else asked)
    print(f"numba kernels ready ({', '.join(done)}) in {time.perf_counter() - t0:.1f} s")
