"""Deploying a controller: C99 code, MATLAB/JSON matrices and replay of recorded logs.

Numerics only (no I/O); the commands ``atbmw export`` and ``atbmw replay`` are in
:mod:`atbmw_tool.workflows.export`. Named ``deploy`` because ``export`` is an API function.
"""
