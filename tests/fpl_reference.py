"""The truck's FPL built from its public blocks, for the tests of its linear tuning."""

from __future__ import annotations

import dataclasses

from suspension_ocp.control.fpl import fpl
from suspension_ocp.control.fpl_linear import fpl_linear_family, fpl_parameter_vector
from suspension_ocp.control.fuzzy_pid import fuzzy_pid
from suspension_ocp.control.impedance import ImpedanceParams, impedance
from suspension_ocp.control.state_feedback import lqg
from suspension_ocp.models.quarter_car import quarter_car
from suspension_ocp.params import VehicleParams
from suspension_ocp.studies import design_rules as rules
from suspension_ocp.synthesis.kalman import discrete_kalman, road_velocity_intensity
from suspension_ocp.synthesis.lqr import paper_lqr

PERIOD = 1e-3
ROAD = dict(roughness="C", speed=10.0)
# LQR weights of (30)-(31) in their units, near the design rules' for the truck on class C
WEIGHTS = dict(q1=5e4, q2=5e3, q3=0.05, q4=0.18, r=1.5e-10)


class FPLSetup:
    """The truck's FPL blocks on the quarter car, built from the public blocks."""

    def __init__(self) -> None:
        self.vehicle = VehicleParams.paper()
        self.qc = quarter_car(self.vehicle)
        self.car = self.qc.linearize()
        self.limit = 86e3
        kf = discrete_kalman(self.car, period=PERIOD,
                             process_noise=road_velocity_intensity("C", 10.0))
        self.lqg = lqg(self.qc, lqr_result=paper_lqr(self.car, **WEIGHTS), kalman_result=kf,
                       period=PERIOD, force_limit=self.limit)
        self.washout = rules.fpl_washout_frequency(self.vehicle)
        self.impedance, _ = rules.fpl_impedance(self.vehicle)
        self.gains, _ = rules.fpl_position_gains(self.vehicle, limit=self.limit,
                                                 washout_frequency=self.washout)
        self.family = fpl_linear_family(self.qc, lqg=self.lqg, gains=self.gains, period=PERIOD)
        self.theta0 = fpl_parameter_vector(self.impedance, self.gains, self.washout)

    def controller(self, theta):
        """The FPL Controller at parameters theta (the corrections scaled with K0)."""
        g = self.gains
        gains = dataclasses.replace(
            g, proportional_gain=theta[3], integral_gain=theta[4], derivative_gain=theta[5],
            proportional_correction=g.proportional_correction * theta[3] / g.proportional_gain,
            integral_correction=g.integral_correction * theta[4] / g.integral_gain,
            derivative_correction=g.derivative_correction * theta[5] / g.derivative_gain,
            integral_leak_frequency=theta[6])
        imp = ImpedanceParams(target_mass=theta[0], target_damping=theta[1],
                              target_stiffness=theta[2])
        return fpl(self.qc, lqg=self.lqg, impedance=impedance(self.qc, imp, period=PERIOD),
                   position=fuzzy_pid(self.qc, gains, period=PERIOD),
                   force_limit=self.limit, washout_frequency=theta[6])
