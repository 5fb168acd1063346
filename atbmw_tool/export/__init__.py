"""Deploying a controller: C99 code, MATLAB/JSON matrices, and replay of recorded logs."""
