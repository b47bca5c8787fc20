"""System identification from logs: the pilot (McRuer crossover model), the vehicle, rate saturation.

- :mod:`.pilot`: ``Kp (TL s + 1)/(TI s + 1) exp(-tau s)`` from tracking error to stick, in the
  frequency domain at the forcing frequencies of a sum-of-sines task, else by an output-error fit
  with a delay search; covariance, VAF, confidence.
- :mod:`.vehicle`: stick (or surface command) to body rate, low order with a delay; the actuator's
  time constant where its position is logged; the path split at the logged surface.
- :mod:`.episode`: the pilot's describing function at a PIO's own frequency, from the episode's
  first harmonics, and a pilot model pinned to it.
- :mod:`.saturation`: the actuator's rate limit from plateaus of its rate, the saturated share and
  intervals, the autopilot's own limit flags.
- :mod:`.travel`: the stick's travel limit, where the log shows the stick held at a stop.
- :mod:`.loop`: crossover frequency and phase margin of the identified loop.
- :mod:`.grid`: signals onto one uniform grid over their longest common gap-free stretch.

The whole analysis of a log is :func:`pio_inspect.analysis.analyse_record`.
"""

from __future__ import annotations

from .episode import EpisodeResponse, episode_response, pin_pilot
from .grid import Grid, GridError, common_grid
from .loop import loop_margins, open_loop
from .pilot import (
    PilotModelFit,
    PilotParams,
    find_forcing,
    fit_pilot_frequency,
    fit_pilot_regulation,
    fit_pilot_time,
    pilot_response,
    regulation_error,
    regulation_errors,
    response_std,
    simulate_pilot,
)
from .saturation import (
    AutopilotEvidence,
    SaturationReport,
    autopilot_evidence,
    estimate_rate_limit,
    saturation_report,
)
from .vehicle import (
    ActuatorFit,
    SurfacePath,
    VehicleModelFit,
    fit_actuator,
    fit_surface_path,
    fit_vehicle,
)

__all__ = [
    "ActuatorFit",
    "AutopilotEvidence",
    "EpisodeResponse",
    "Grid",
    "GridError",
    "PilotModelFit",
    "PilotParams",
    "SaturationReport",
    "SurfacePath",
    "VehicleModelFit",
    "autopilot_evidence",
    "common_grid",
    "episode_response",
    "estimate_rate_limit",
    "find_forcing",
    "fit_actuator",
    "fit_pilot_frequency",
    "fit_pilot_regulation",
    "fit_pilot_time",
    "fit_surface_path",
    "fit_vehicle",
    "loop_margins",
    "open_loop",
    "pilot_response",
    "pin_pilot",
    "regulation_error",
    "regulation_errors",
    "response_std",
    "saturation_report",
    "simulate_pilot",
]
