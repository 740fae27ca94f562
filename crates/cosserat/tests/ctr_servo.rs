//! Resolved-rate servoing along a small "V": the corners are reached within the tolerance,
//! unloaded and under a constant 0.4 N force along −z, without leaving the valid, stable set.

use cosserat::Wrench;
use cosserat::ctr::servo::{ServoOptions, VPath, home_configuration, servo_v};
use cosserat::ctr::{CtrModel, CtrOptions, CtrRobot, CtrSolver};
use cosserat::jacobian::Integrator;
use nalgebra::Vector3;

#[test]
fn servo_reaches_the_corners_of_a_small_v_loaded_and_unloaded() {
    let model = CtrModel::new(CtrRobot::table1());
    let opts = CtrOptions::paper(Integrator::AdamsBashforth4 { step: 0.01 });
    let mut solver = CtrSolver::new(&model, opts).unwrap();
    let q0 = home_configuration();
    let tip = solver
        .solve(&q0, &Wrench::zero())
        .unwrap()
        .world_from_tip
        .translation
        .vector;
    let path = VPath::new(tip, 0.01, 0.01, Vector3::x(), Vector3::z());
    let options = ServoOptions {
        step_length: 2.5e-3,
        ..ServoOptions::default()
    };
    for w in [
        Wrench::zero(),
        Wrench::new(Vector3::new(0.0, 0.0, -0.4), Vector3::zeros()),
    ] {
        solver.reset();
        let r = servo_v(&mut solver, &q0, &w, &path, &options).unwrap();
        assert!(r.all_stable);
        for (k, e) in r.corner_errors.iter().enumerate() {
            assert!(
                *e <= options.tolerance,
                "corner {k}: {e:e} m (force {:?})",
                w.force
            );
        }
        assert!(r.max_error <= 0.5e-3, "max error {:e}", r.max_error);
        for s in &r.steps {
            model.robot().validate_configuration(&s.q).unwrap();
            assert_eq!(s.backbone.len(), options.shape_points);
        }
    }
}
