"""The browser viewer (``footplan view``): a plan's terrain, footholds, friction cones, CoM and
swing paths and an animated biped, served by viser on this machine's loopback interface.

An edge, like :mod:`footplan.viz` below it (whose :class:`~footplan.viz.scene3d.Scene3D` it
draws): viser, the ``viz`` extra, is imported only when a viewer starts
(:mod:`footplan.viewer.server`); :mod:`footplan.viewer.address` checks where it may listen.
"""

from footplan.viewer.address import DEFAULT_HOST, DEFAULT_PORT, Address, check_address

__all__ = ["DEFAULT_HOST", "DEFAULT_PORT", "Address", "check_address"]
