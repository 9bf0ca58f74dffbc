"""The hardware layer: the :class:`Hardware` protocol and the one control loop every mode runs.

- :mod:`~gaitsym.hardware.base`: :class:`Hardware` (what a mode provides: IMU and encoder
  samples in, motor commands out), :class:`TickSink` (what records the ticks),
  :func:`run` (the loop; it returns a :class:`RunSummary`), the samples
  :class:`ImuSample` and :class:`EncoderSample`;
- :mod:`~gaitsym.hardware.replay`: the replay mode, logged streams
  (:class:`SensorStreams`) served tick by tick (:func:`replay_hardware`);
- :mod:`~gaitsym.hardware.playback`: :class:`Playback` (arrays as a hardware mode) and
  :class:`TickCollector` (the ticks in memory);
- :mod:`~gaitsym.hardware.recording`: :class:`LogSink` (the ticks to an MCAP session log)
  and :func:`record_session`.

The names are imported lazily.
"""

from typing import TYPE_CHECKING

from gaitsym._lazy import lazy_exports

if TYPE_CHECKING:
    from gaitsym.hardware.base import (
        EncoderSample as EncoderSample,
        Hardware as Hardware,
        ImuSample as ImuSample,
        RunSummary as RunSummary,
        TickSink as TickSink,
        run as run,
    )
    from gaitsym.hardware.playback import Playback as Playback, TickCollector as TickCollector
    from gaitsym.hardware.recording import LogSink as LogSink, record_session as record_session
    from gaitsym.hardware.replay import (
        SensorStreams as SensorStreams,
        replay_hardware as replay_hardware,
    )

__getattr__, __dir__, __all__ = lazy_exports(__name__, __file__)
