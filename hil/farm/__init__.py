"""A board farm on labgrid: places of a labgrid coordinator as targets (labgrid:PLACE), flashing through a
place's serial port, ``hil farm up`` (labgrid's coordinator and exporters with virtual Megas) and campaigns
spread over places. Needs the [farm] extra (labgrid); nothing here imports labgrid until a farm is used.

May import: hil.board (the virtual Megas) and hil's base modules, and labgrid, grpc and serial; never hil.session, hil.check, hil.campaign or hil.cli.
"""
