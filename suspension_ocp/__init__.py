"""suspension_ocp: optimal-control design toolkit for active vehicle suspensions.

The main API, one import away (as python-control does)::

    import suspension_ocp as so

    plant = so.quarter_car()                       # Table 4 truck, CasADi Functions
    road = so.iso8608_road("C", speed=10.0, duration=10.0, dt=1e-3, seed=0)
    design = so.build_design("lqr", ideal_force=True)  # or vehicle=so.load_vehicle("car").vehicle
    result = so.simulate(design.plant, design.controller, road, dt=design.dt)
    margins = so.loop_margins(design.margin_plant, design.margin_controller.linearize())

Every name here lives in one module of the package (``so.simulate`` is
:func:`suspension_ocp.sim.simulate.simulate`); the layers are described in
``docs/architecture.md``.
"""

from .control.base import Controller, cascade, make_controller
from .control.force_loop import force_loop
from .control.fpl import fpl
from .control.fuzzy_pid import FuzzyPIDGains, fuzzy_pid
from .control.impedance import ImpedanceParams, impedance
from .control.passive import ideal_force, passive
from .control.state_feedback import lqg, state_feedback
from .exceptions import (
    ControllerError,
    DivergenceError,
    InfeasibleDesignError,
    OutputError,
    ParameterError,
    RoadError,
    SimulationError,
    SimulationWarning,
    SuspensionOCPError,
    SynthesisError,
)
from .models.coupled import hydraulic_quarter_car
from .models.hydraulic.params import ActuatorParams
from .models.hydraulic.sizing import check_actuator, size_actuator
from .models.linear import LinearSystem
from .models.plant import Plant
from .models.quarter_car import quarter_car
from .params import VehicleParams
from .road.iso8608 import iso8608_road
from .road.measured import measured_road
from .road.profile import RoadProfile, bump_road, flat_road
from .sim.batch import simulate_batch
from .sim.result import SimulationResult
from .sim.simulate import simulate
from .sim.steps import StepChoice, choose_step
from .studies.design_file import DesignSpec, load_vehicle
from .studies.designs import Design, DesignWarning, build_design, design_names
from .synthesis.closed_loop import discrete_closed_loop, lifted_plant, loop_transfer
from .synthesis.covariance import closed_loop_rms, controller_rms, sampled_closed_loop_rms
from .synthesis.h2 import RMSBounds, h2_state_feedback, pareto_front
from .synthesis.inverse_lqr import inverse_lqr
from .synthesis.kalman import discrete_kalman, kalman, road_velocity_intensity
from .synthesis.loop_plants import VehiclePolytope, with_actuator_lag
from .synthesis.lqr import lqr, paper_lqr
from .synthesis.lqr_tuning import search_lqr_weights
from .synthesis.margin_floor import MarginFloor
from .synthesis.margin_h2 import margin_h2_design
from .synthesis.margin_pareto import margin_pareto_front
from .synthesis.margins import loop_margins, margin_check, robust_margins
from .synthesis.state_feedback_limit import StateFeedbackLimit, state_feedback_limit
from .version import __version__

__all__ = [
    "__version__",
    # parameters and models
    "VehicleParams",
    "ActuatorParams",
    "Plant",
    "LinearSystem",
    "quarter_car",
    "hydraulic_quarter_car",
    "size_actuator",
    "check_actuator",
    "load_vehicle",
    # roads
    "RoadProfile",
    "iso8608_road",
    "bump_road",
    "flat_road",
    "measured_road",
    # controllers
    "Controller",
    "make_controller",
    "cascade",
    "passive",
    "ideal_force",
    "state_feedback",
    "lqg",
    "impedance",
    "ImpedanceParams",
    "fuzzy_pid",
    "FuzzyPIDGains",
    "fpl",
    "force_loop",
    # synthesis and analysis
    "lqr",
    "paper_lqr",
    "kalman",
    "discrete_kalman",
    "road_velocity_intensity",
    "closed_loop_rms",
    "controller_rms",
    "sampled_closed_loop_rms",
    "RMSBounds",
    "h2_state_feedback",
    "pareto_front",
    "inverse_lqr",
    "search_lqr_weights",
    "state_feedback_limit",
    "StateFeedbackLimit",
    "with_actuator_lag",
    "VehiclePolytope",
    "MarginFloor",
    "margin_h2_design",
    "margin_pareto_front",
    "discrete_closed_loop",
    "lifted_plant",
    "loop_transfer",
    "loop_margins",
    "margin_check",
    "robust_margins",
    # simulation and designs
    "simulate",
    "simulate_batch",
    "SimulationResult",
    "choose_step",
    "StepChoice",
    "Design",
    "DesignSpec",
    "DesignWarning",
    "build_design",
    "design_names",
    # errors
    "SuspensionOCPError",
    "ParameterError",
    "RoadError",
    "ControllerError",
    "SimulationError",
    "DivergenceError",
    "SynthesisError",
    "InfeasibleDesignError",
    "OutputError",
    "SimulationWarning",
]
