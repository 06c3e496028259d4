"""Sweeps: the demo's pipeline over conditions, seeds and perturbed arms, on Dask distributed.

:mod:`bmc.sweep.tasks` defines a task (one condition, seed and perturbation; its id a digest of
its definition) and the function a worker runs; :mod:`bmc.sweep.engine` runs a sweep's tasks on a
cluster, keeps their records and writes the summary (:mod:`bmc.report.sweep`). ``bmc sweep``
(:mod:`bmc.cli.sweep`) is its command. Import the module you need.
"""
