"""Path-in, path-out steps behind the commands: one module per pipeline stage.

``design`` (design, check), ``tune`` (tune-pid, margins), ``simulate`` (simulate,
linearize), ``tracking`` (nrte), ``identify``, ``datasets`` and ``report``. Each reads specs
and logs through :mod:`atbmw_tool.io`, calls the numerics and writes its outputs atomically.
"""
