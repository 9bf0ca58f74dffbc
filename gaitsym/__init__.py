"""gaitsym: replay, measure and test the assist-as-needed hip-exoskeleton controller.

The library behind the ``gaitsym`` command. Sub-packages:

- :mod:`gaitsym.control`: the AAN controller (pure, deterministic, no I/O, no clock).
- :mod:`gaitsym.hardware`: the Hardware protocol and the one control loop.
- :mod:`gaitsym.logs`: MCAP session logs.
- :mod:`gaitsym.sim`: the simulated subject and study protocol.
- :mod:`gaitsym.biomech`: C3D, joint centres, hip angles, events, inverse dynamics.
"""

from gaitsym.errors import GaitsymError

__version__ = "0.1.0"

__all__ = ["GaitsymError", "__version__"]
