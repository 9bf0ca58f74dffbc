"""Biomechanics: from a C3D file to hip angles, gait events, strides and hip moments.

- :mod:`~gaitsym.biomech.c3d`: the C3D reader (the only ezc3d import): :func:`read_c3d`
  gives a :class:`C3DTrial` (markers, force plates, stored events);
- :mod:`~gaitsym.biomech.subject`: a subject's anthropometrics (:func:`load_subject`,
  :class:`Subject`);
- :mod:`~gaitsym.biomech.trial`: :func:`analyse_trial` (joint centres, hip angles, events,
  strides, inverse-dynamics hip moments) gives a :class:`TrialResult`;
- the stages: ``markersets``, ``joint_centres``, ``kinematics``, ``events``, ``strides``,
  ``segments``, ``dynamics``, ``filtering``, ``processing``, ``plausibility``, ``model``.

The names above are imported lazily, so importing a light module of this package does not
load scipy or ezc3d.
"""

from typing import TYPE_CHECKING

from gaitsym._lazy import lazy_exports

if TYPE_CHECKING:
    from gaitsym.biomech.c3d import C3DTrial as C3DTrial, read_c3d as read_c3d
    from gaitsym.biomech.subject import Subject as Subject, load_subject as load_subject
    from gaitsym.biomech.trial import TrialResult as TrialResult, analyse_trial as analyse_trial

__getattr__, __dir__, __all__ = lazy_exports(__name__, __file__)
