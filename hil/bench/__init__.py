"""``hil bench``: one command that measures speed, cost and headroom of the rig and the firmware.

``run_bench(BenchConfig)`` runs every measurement and returns a ``BenchResult`` whose
``figures`` carry value, unit, target and how each was measured; ``format_report`` prints
them, ``compare`` sets them beside a previous ``--json`` output.
"""

