"""The clearing benchmark: the paper's Table IV protocol over methods, object counts and repeats.

A sweep (:class:`~executive.bench.sweep.BenchSpec`) expands into independent, seeded runs
(:class:`~executive.bench.sweep.RunSpec`): run ``k`` draws one random scene from a seed derived from
the base seed, the object count and the repeat index, and every method clears that same scene. Runs
go to a local process pool or to Ray tasks (``executors``), each worker builds its own
:class:`executive.mission.Mission` (``worker``); every finished run is one line of ``results.jsonl``
(``results``), from which alone the Table-IV-like ``table.md`` (``table``), the plots (``plots``)
and the speed report (``profile``) are computed. ``pgs bench`` (``executive.commands.bench``) is the
command line.
"""
