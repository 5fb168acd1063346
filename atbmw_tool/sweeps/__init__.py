"""Robustness sweeps (the numerics of ``atbmw sweep``; the package is ``sweeps`` because the
public API function is ``sweep``, and no public name may equal a module's name): sample a population of plants, run them in chunks, summarize.

:mod:`.sampling` draws the plants (perturbations, identification covariance, given
plants, un-modelled lag and delay), :mod:`.margins` evaluates loop margins of many
plants at once, :mod:`.summary` turns the rows into yields, quantiles and a
Clopper-Pearson bound, and :mod:`.engine` (the only module importing dask) runs the
chunks on a LocalCluster or an existing Dask cluster.
"""
