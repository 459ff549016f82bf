"""Plant simulator of the mecanum robot and the float64 reference of the firmware pipeline.

Entry points: `plant.world.World` (steppable closed-loop world the rig drives),
`plant.sim.run_closed_loop` (world + reference controller), `plant.reference.Pipeline`.

May import: numpy, scipy, numba, matplotlib (plots.py) and the standard library; never hil (the rig is built on the plant,
not the other way).
"""
