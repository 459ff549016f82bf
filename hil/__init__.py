"""mecanum-hil: the rig that runs HIL sessions against the controller firmware.

Subpackages: ``hil.link`` (transports), ``hil.record`` (MCAP), and the session
and command-line modules on top of them.

May import: plant and the standard library. Layers (tests/meta/test_layers.py): base modules
(errors, paths, params, settings, timeout, elf, dialect, protocol, signing, timing, summary) < link, record,
board < faults < replay, plots < session < check, campaign, pytest_plugin < bench < cli.
"""

__version__ = "0.1.0"
