"""Monte-Carlo sweeps of the loop on Dask distributed (no rclpy here).

- ``plan``: the axes (plant variations, seeds, inertia error and LuGre parameters as a grid or a random sample,
  a relative factor on the controller's gains, controllers) and the runs they make, each a list of overrides;
- ``tasks``: one Dask task = one simulate_batch of runs, each row scored by the scorer's ``score_signals``;
- ``runner``: the embedded LocalCluster or a user's scheduler, the progress bar, the results as a pyarrow Table;
- ``results``: Parquet files (one row per run, the sweep's plan in the file's metadata);
- ``report``: Markdown statistics per controller and the figures;
- ``rerun``: one row again through the node graph, scored from its bag and compared with the row.

Command line: ``bringup_scripts/run_sweep.py``; user guide: ``docs/sweeps.md``.
"""
