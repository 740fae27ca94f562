//! The shape pass of any robot solver: the plain passes — the shape output, the quasi-Newton
//! residuals, a robot's own checks — as a mode of the one propagator
//! ([`crate::jacobian::propagation`]), written once. The robot adds only what is its own, a
//! [`SampleVisitor`]: extra states integrated along the pass (the CTR's tube-1 angle ψ₁, the
//! TDCR's tendon lengths) and its sample at a requested arc length. [`ShapePass`] owns the
//! propagator and its buffers, records the samples in request order, keeps the residual and the
//! extra states at the pass's end, and turns a failed pass into the robot's error.
//!
//! The extra states are left out of the adaptive error norm and samples come from the
//! integrator's dense output ([`PassVisitor`]), so a visited pass takes the steps of the pass
//! with the same columns from the same unknowns: same tip, same residual, and a sample at the
//! tip is the tip.

use crate::jacobian::propagation::{Columns, PassVisitor, Propagator, Shot, ShotFailure};
use crate::jacobian::{Integrator, Point, RobotModel};
use crate::robot::warm::PlainPass;
use crate::{ModelError, SolveError, Wrench};
use nalgebra::IsometryMatrix3;
use std::fmt::Debug;

/// What a robot adds to the propagator's pass for its shape output: extra Euclidean states
/// (continuous across breakpoints, out of the error norm) and its sample at an arc length.
pub(crate) trait SampleVisitor<M: RobotModel + ?Sized> {
    /// The robot's sample at one arc length.
    type Sample: Clone + Debug;
    /// The robot's error, which a failed pass becomes (a model error as itself, an integration
    /// failure as [`SolveError::IntegrationFailed`] at the pass's unknowns).
    type Error: From<ModelError> + From<SolveError>;

    /// Number of extra states for `model`.
    fn extra_dim(&self, model: &M) -> usize;
    /// Their values at the base `s₀`, written into `extra`.
    fn base(&self, model: &M, unknowns: &[f64], q: &[f64], w: &Wrench, extra: &mut [f64]);
    /// Their derivatives at the point `at`, into `dx`.
    fn rhs(&self, model: &M, at: &Point<'_>, extra: &[f64], dx: &mut [f64]);
    /// The sample at arc length `s`, in the segment `at.segment` (which starts at
    /// `breaks[at.segment]`), from the model's state and pose in `at` and the extra states.
    fn sample(
        &self,
        model: &M,
        s: f64,
        breaks: &[f64],
        at: &Point<'_>,
        extra: &[f64],
    ) -> Self::Sample;
}

/// The plain passes of a robot solver, over one propagator and its buffers (reused: a pass
/// allocates nothing once its buffers have grown to the request).
#[derive(Clone, Debug)]
pub(crate) struct ShapePass<'m, M: RobotModel + ?Sized, V: SampleVisitor<M>> {
    prop: Propagator<'m, M>,
    shot: Shot,
    visitor: V,
    /// The samples of the last visited pass, in request order.
    recorded: Vec<Option<V::Sample>>,
    /// The extra states at the end of the last visited pass.
    extra: Vec<f64>,
}

/// The adapter from a [`SampleVisitor`] to the propagator's [`PassVisitor`]: records the
/// samples (when they are wanted) and the extra states at the end.
struct Recorder<'a, M: RobotModel + ?Sized, V: SampleVisitor<M>> {
    model: &'a M,
    visitor: &'a V,
    out: Option<&'a mut [Option<V::Sample>]>,
    extra: &'a mut [f64],
}

impl<M: RobotModel + ?Sized, V: SampleVisitor<M>> PassVisitor<M> for Recorder<'_, M, V> {
    fn extra_dim(&self) -> usize {
        self.extra.len()
    }

    fn base(&mut self, unknowns: &[f64], q: &[f64], w: &Wrench, extra: &mut [f64]) {
        self.visitor.base(self.model, unknowns, q, w, extra);
    }

    fn rhs(&mut self, at: &Point<'_>, extra: &[f64], dx: &mut [f64]) {
        self.visitor.rhs(self.model, at, extra, dx);
    }

    fn sample(&mut self, index: usize, s: f64, breaks: &[f64], at: &Point<'_>, extra: &[f64]) {
        if let Some(out) = self.out.as_deref_mut() {
            out[index] = Some(self.visitor.sample(self.model, s, breaks, at, extra));
        }
    }

    fn end(&mut self, _at: &Point<'_>, extra: &[f64]) {
        self.extra.copy_from_slice(extra);
    }
}

impl<'m, M: RobotModel + ?Sized, V: SampleVisitor<M> + Default> ShapePass<'m, M, V> {
    /// The pass of `model` with `integrator` (validated).
    pub(crate) fn new(model: &'m M, integrator: Integrator) -> Result<Self, ModelError> {
        let visitor = V::default();
        Ok(Self {
            prop: Propagator::new(model, integrator)?,
            shot: Shot::new(),
            extra: vec![0.0; visitor.extra_dim(model)],
            visitor,
            recorded: Vec::new(),
        })
    }
}

impl<M: RobotModel + ?Sized, V: SampleVisitor<M>> ShapePass<'_, M, V> {
    /// The distal residual b of the last pass.
    pub(crate) fn last_residual(&self) -> &[f64] {
        &self.shot.residual
    }

    /// The visitor's extra states at the end of the last visited pass (e.g. the TDCR's tendon
    /// lengths).
    pub(crate) fn extra_at_end(&self) -> &[f64] {
        &self.extra
    }

    /// A plain pass without samples that integrates the visitor's extra states: [`Self::run`]
    /// with no columns and nothing recorded (e.g. the TDCR's checks and tendon lengths).
    pub(crate) fn run_unsampled(
        &mut self,
        unknowns: &[f64],
        q: &[f64],
        w: &Wrench,
    ) -> Result<IsometryMatrix3<f64>, V::Error> {
        self.run(Columns::None, unknowns, q, w, &[], None)
    }

    /// A pass with the sensitivity `columns` (none: a plain pass; all: the steps of a
    /// derivative-propagation pass) that integrates the visitor's extra states and, when `out`
    /// is given, records the visitor's sample at each of `samples` (any order) into it (in
    /// request order). The tip pose back, the residual in [`Self::last_residual`], the extra
    /// states in [`Self::extra_at_end`].
    pub(crate) fn run(
        &mut self,
        columns: Columns,
        unknowns: &[f64],
        q: &[f64],
        w: &Wrench,
        samples: &[f64],
        mut out: Option<&mut Vec<V::Sample>>,
    ) -> Result<IsometryMatrix3<f64>, V::Error> {
        if let Some(o) = out.as_mut() {
            o.clear();
        }
        self.recorded.clear();
        if out.is_some() {
            self.recorded.resize_with(samples.len(), || None);
        }
        let mut recorder = Recorder {
            model: self.prop.model,
            visitor: &self.visitor,
            out: out.is_some().then_some(self.recorded.as_mut_slice()),
            extra: &mut self.extra,
        };
        self.prop
            .shoot_visiting(
                unknowns,
                q,
                w,
                columns,
                samples,
                &mut self.shot,
                Some(&mut recorder),
            )
            .map_err(|e| match e {
                ShotFailure::Model(e) => V::Error::from(e),
                ShotFailure::Integration(e) => SolveError::integration(e, unknowns).into(),
            })?;
        if let Some(o) = out {
            o.extend(self.recorded.drain(..).flatten());
        }
        Ok(self.shot.tip)
    }
}

/// The quasi-Newton residual pass: the propagator's plain pass without the visitor (its extra
/// states cost nothing here) and without samples, the residual exactly as a Newton iteration of
/// [`crate::jacobian::JacobianSolver`] evaluates it.
impl<M: RobotModel + ?Sized, V: SampleVisitor<M>> PlainPass for ShapePass<'_, M, V> {
    type Error = V::Error;

    fn residual(
        &mut self,
        x: &[f64],
        q: &[f64],
        w: &Wrench,
        r: &mut [f64],
    ) -> Result<Option<IsometryMatrix3<f64>>, V::Error> {
        match self.prop.shoot(x, q, w, Columns::None, &[], &mut self.shot) {
            Ok(()) => {
                r.copy_from_slice(&self.shot.residual);
                Ok(r.iter().all(|v| v.is_finite()).then_some(self.shot.tip))
            }
            Err(ShotFailure::Model(e)) => Err(e.into()),
            Err(ShotFailure::Integration(_)) => Ok(None),
        }
    }
}
