//! The options of every robot solver: one type, [`RobotOptions`], whose defaults come from the
//! robot ([`RobotDefaults`], a zero-sized marker per robot: [`crate::ctr::Ctr`],
//! [`crate::tdcr::Tdcr`]), so that `CtrOptions` and `TdcrOptions` are aliases of it and the next
//! robot gets the same fields, validation and Jacobian-solver setup for free.

use crate::ModelError;
use crate::jacobian::{FiniteDifference, Integrator, JacobianOptions, ShootingJacobian};
use crate::solver::NewtonOptions;
use std::fmt;
use std::marker::PhantomData;

/// What a robot's options default to where the robots differ (the integrator and the Newton
/// settings: accuracy first for the CTR, the benchmark's rate for the TDCR); every other field
/// of [`RobotOptions`] has one default for every robot. Implemented by a zero-sized marker per
/// robot, next to its solver.
pub trait RobotDefaults {
    /// The default integrator.
    fn integrator() -> Integrator;
    /// The default Newton options of a shooting solve.
    fn newton() -> NewtonOptions;
}

/// Options of a robot solver ([`crate::ctr::CtrSolver`] with `R` = [`crate::ctr::Ctr`],
/// alias `CtrOptions`; [`crate::tdcr::TdcrSolver`] with `R` = [`crate::tdcr::Tdcr`], alias
/// `TdcrOptions`); [`Default`] takes `R`'s [`RobotDefaults`]. Build one by functional record
/// update from a default, e.g. `CtrOptions { integrator, ..CtrOptions::default() }`.
pub struct RobotOptions<R> {
    /// The integrator. Default: the robot's ([`RobotDefaults::integrator`]) — the CTR's adaptive
    /// Dormand–Prince 5(4) at tolerance [`CtrOptions::DEFAULT_TOLERANCE`] (the fixed-step
    /// integrators' usual step is [`CtrOptions::DEFAULT_STEP`], 0.01 m); the TDCR's
    /// Dormand–Prince 5 at a fixed step of [`TdcrOptions::DEFAULT_STEP`] (40 mm), ten steps on
    /// the benchmark robot: along `cosserat bench tdcr-warm`'s trajectories, tensions up to 4.5 N
    /// under a turning 0.2 N tip force, the tip is within ~2e-7 m of a dp45 1e-12 solve; under
    /// 0.94 N with a 0.05 N·m tip moment (`tests/tdcr_independent.rs`) within 1.2 µm and
    /// 12 µrad, where 20 mm gives 1e-7 m and 1 µrad at half the rate (the `tdcr_bench` example
    /// has the work–precision of the others).
    ///
    /// [`CtrOptions::DEFAULT_TOLERANCE`]: crate::ctr::CtrOptions::DEFAULT_TOLERANCE
    /// [`CtrOptions::DEFAULT_STEP`]: crate::ctr::CtrOptions::DEFAULT_STEP
    /// [`TdcrOptions::DEFAULT_STEP`]: crate::tdcr::TdcrOptions::DEFAULT_STEP
    pub integrator: Integrator,
    /// Newton options of each shooting solve. Default: the robot's ([`RobotDefaults::newton`])
    /// — the CTR's residual tolerance 1e-12 in 1/m; the TDCR's 1e-8 in the scaled units of the
    /// residual, strains and 1/m (a tip-curvature residual of 1e-8 /m moves the benchmark
    /// robot's tip by ~1e-9 m, below the integration error), at most 30 iterations, step cap 2
    /// in those units.
    pub newton: NewtonOptions,
    /// Source of `B_u` in the Newton step (default: derivative propagation).
    pub shooting_jacobian: ShootingJacobian,
    /// Finite-difference settings of the IVP/BVP finite-difference methods (default central).
    pub finite_difference: FiniteDifference,
    /// Arc lengths (besides the tip) at which a compute also returns `J^s`, `C^s` and `∂p/∂q`
    /// (default none): for the CTR in `[0, β₁ + L₁]` for every configuration solved, for the
    /// TDCR in `[0, L]`.
    pub arc_lengths: Vec<f64>,
    /// Whether every solve also runs the elastic-stability test ([`crate::jacobian::stability`],
    /// the conjugate-point criterion; default true): in the derivative-propagation pass of a
    /// compute by that method (no extra pass), else one extra pass with the unknowns'
    /// sensitivities.
    pub stability_check: bool,
    /// The smallest step of a quasi-static path (the cold paths and a warm move's path past a
    /// fold, `crate::robot::path`; default 1/256): where a step that stays on its branch would
    /// be smaller, the branch ends at a fold and the path lands on the equilibrium the robot
    /// snaps to. Checked by [`RobotOptions::validate`].
    pub min_continuation_step: f64,
    /// Whether warm solves first take the shared quasi-Newton path (default true): from a
    /// prediction by the last solutions along the trajectory (the branch's tangent, the fit of
    /// the solutions, else the robot's guess: the CTR's last solution, the TDCR's statics guess
    /// plus its extrapolated defect), plain passes only (a compute by derivative propagation
    /// lets that pass evaluate the point expected to meet the tolerance), with the last `B_u`
    /// updated by Broyden's rank-one formula and refreshed exactly when a step fails to reduce
    /// the residual; if it does not converge within 12 steps, the full solve runs
    /// ([`RobotSolution::warm_fallback`](super::RobotSolution::warm_fallback)): for the CTR the
    /// Newton solve with `B_u` by [`RobotOptions::shooting_jacobian`] and load continuation, for
    /// the TDCR Newton, its continuation and its cold path. Off: every warm solve is the full
    /// solve.
    pub fast_forward: bool,
    /// The robot whose defaults these are (a type-level marker, no data: write `robot:
    /// PhantomData`, or take it from a default by `..`).
    pub robot: PhantomData<R>,
}

impl<R: RobotDefaults> Default for RobotOptions<R> {
    /// The robot's integrator and Newton options ([`RobotDefaults`]); `B_u` by derivative
    /// propagation, central finite differences, no extra arc lengths, the stability test on,
    /// smallest path step 1/256, the quasi-Newton warm path on.
    fn default() -> Self {
        Self {
            integrator: R::integrator(),
            newton: R::newton(),
            shooting_jacobian: ShootingJacobian::Propagation,
            finite_difference: FiniteDifference::central(),
            arc_lengths: Vec::new(),
            stability_check: true,
            min_continuation_step: crate::robot::path::MIN_STEP,
            fast_forward: true,
            robot: PhantomData,
        }
    }
}

impl<R> RobotOptions<R> {
    /// Checks what the Jacobian solver does not: [`Self::min_continuation_step`] finite and in
    /// `(0, 1]`. Every robot solver calls it when it is made.
    pub fn validate(&self) -> Result<(), ModelError> {
        let h = self.min_continuation_step;
        if !(h.is_finite() && h > 0.0 && h <= 1.0) {
            return Err(ModelError::InvalidOption {
                name: "min_continuation_step",
                value: h,
                requirement: "finite and in (0, 1]",
            });
        }
        Ok(())
    }

    /// The options of the robot's [`crate::jacobian::JacobianSolver`].
    pub(crate) fn jacobian_options(&self) -> JacobianOptions {
        JacobianOptions {
            integrator: self.integrator,
            newton: self.newton,
            shooting_jacobian: self.shooting_jacobian,
            finite_difference: self.finite_difference,
            arc_lengths: self.arc_lengths.clone(),
        }
    }

    /// The fields, for the impls that must not ask anything of the marker `R`.
    #[allow(clippy::type_complexity)]
    fn fields(
        &self,
    ) -> (
        &Integrator,
        &NewtonOptions,
        &ShootingJacobian,
        &FiniteDifference,
        &Vec<f64>,
        &bool,
        &f64,
        &bool,
    ) {
        (
            &self.integrator,
            &self.newton,
            &self.shooting_jacobian,
            &self.finite_difference,
            &self.arc_lengths,
            &self.stability_check,
            &self.min_continuation_step,
            &self.fast_forward,
        )
    }
}

// By hand: a derive would ask `R: Clone` (`Debug`, `PartialEq`) of the marker.
impl<R> Clone for RobotOptions<R> {
    fn clone(&self) -> Self {
        Self {
            integrator: self.integrator,
            newton: self.newton,
            shooting_jacobian: self.shooting_jacobian,
            finite_difference: self.finite_difference,
            arc_lengths: self.arc_lengths.clone(),
            stability_check: self.stability_check,
            min_continuation_step: self.min_continuation_step,
            fast_forward: self.fast_forward,
            robot: PhantomData,
        }
    }
}

impl<R> PartialEq for RobotOptions<R> {
    fn eq(&self, other: &Self) -> bool {
        self.fields() == other.fields()
    }
}

impl<R> fmt::Debug for RobotOptions<R> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("RobotOptions")
            .field("robot", &std::any::type_name::<R>())
            .field("integrator", &self.integrator)
            .field("newton", &self.newton)
            .field("shooting_jacobian", &self.shooting_jacobian)
            .field("finite_difference", &self.finite_difference)
            .field("arc_lengths", &self.arc_lengths)
            .field("stability_check", &self.stability_check)
            .field("min_continuation_step", &self.min_continuation_step)
            .field("fast_forward", &self.fast_forward)
            .finish()
    }
}
