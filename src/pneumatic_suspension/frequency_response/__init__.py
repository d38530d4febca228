"""The road transmissibility of any controller: measured by stepped sines on the
nonlinear model (:mod:`.stepped_sines`), linearised beside it where the controller has
a continuous-time form (:mod:`.linearised`, the ``control`` extra), the two compared
(:mod:`.study`), drawn (:mod:`.figure`) and written (:mod:`.files`). The command line's
``frequency-response`` is :func:`frequency_response` then :func:`write_study`; the guide
is docs/python-control.md.

Example::

    import pneumatic_suspension as ps
    from pneumatic_suspension.frequency_response import frequency_response

    study = frequency_response(ps.load_scenario("examples/scenarios/real_valve.toml"))
    for line in study.problems():  # where the linearised loop does not describe it
        print(line)
"""

from .files import FILES, write_study
from .linearised import (
    DEFAULT_TOLERANCE,
    NOTCH_FLOOR,
    Discrepancy,
    LinearisedResponse,
    NoContinuousForm,
    discrepancies,
    linearised_response,
)
from .road_input import DEFAULT_SPEED, INPUT_FORMS, RigSineRoad, RoadInput, road_input
from .stepped_sines import (
    BODY_TRANSMISSIBILITIES,
    OUTPUTS,
    SETTLED_TOLERANCE,
    TRANSMISSIBILITIES,
    MeasuredResponse,
    SinePoint,
    fit_sine,
    passive_decay_rate,
    quiet_scenario,
    settle_time,
    sine_point,
    stepped_sines,
    transmissibilities,
)
from .study import (
    DEFAULT_AMPLITUDE,
    DEFAULT_FREQUENCIES,
    FrequencyResponseStudy,
    SystemResponse,
    frequency_response,
)

__all__ = [
    "BODY_TRANSMISSIBILITIES",
    "DEFAULT_AMPLITUDE",
    "DEFAULT_FREQUENCIES",
    "DEFAULT_SPEED",
    "DEFAULT_TOLERANCE",
    "FILES",
    "INPUT_FORMS",
    "NOTCH_FLOOR",
    "OUTPUTS",
    "SETTLED_TOLERANCE",
    "TRANSMISSIBILITIES",
    "Discrepancy",
    "FrequencyResponseStudy",
    "LinearisedResponse",
    "MeasuredResponse",
    "NoContinuousForm",
    "RigSineRoad",
    "RoadInput",
    "SinePoint",
    "SystemResponse",
    "discrepancies",
    "fit_sine",
    "frequency_response",
    "linearised_response",
    "passive_decay_rate",
    "quiet_scenario",
    "road_input",
    "settle_time",
    "sine_point",
    "stepped_sines",
    "transmissibilities",
    "write_study",
]
