"""mecanum-hil: the rig that runs HIL sessions against the controller firmware.

Subpackages: ``hil.link`` (transports), ``hil.record`` (MCAP), and the session
and command-line modules on top of them.
"""

__version__ = "0.1.0"
