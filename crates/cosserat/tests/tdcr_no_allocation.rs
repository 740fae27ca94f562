//! A warm TDCR solve and a warm compute by derivative propagation allocate nothing: a counting
//! global allocator in this test binary records every allocation made while they run (with
//! and without a tip force, so Newton iterations run too).
//!
//! A `GlobalAlloc` must be an `unsafe impl` (as in `no_allocation.rs`).
#![allow(unsafe_code)]

use cosserat::Wrench;
use cosserat::jacobian::{Integrator, JacobianMethod};
use cosserat::tdcr::solver::TdcrJacobians;
use cosserat::tdcr::{RodKind, TdcrModel, TdcrOptions, TdcrSolution, TdcrSolver, TendonRobot};
use nalgebra::Vector3;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

// SAFETY: forwards to the system allocator unchanged; only counts calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn tensions(k: usize) -> [f64; 6] {
    let t = 0.02 * k as f64;
    [5.0 + t.sin(), 1.0, 0.5 * t, 2.0, 3.0 + t.cos(), 0.0]
}

#[test]
fn warm_solves_and_computes_allocate_nothing() {
    for kind in [RodKind::Cosserat, RodKind::Kirchhoff] {
        let model = TdcrModel::new(TendonRobot::benchmark(), kind);
        for integrator in [
            Integrator::Rk45 { step: 5e-3 },
            Integrator::AdamsBashforth4 { step: 5e-3 },
        ] {
            for force in [Vector3::zeros(), Vector3::new(0.1, -0.05, 0.0)] {
                let w = Wrench::new(force, Vector3::zeros());
                let options = TdcrOptions {
                    integrator,
                    ..TdcrOptions::default()
                };
                let mut solver = TdcrSolver::new(&model, options).unwrap();
                let mut sol = TdcrSolution::empty();
                let mut jac = TdcrJacobians::empty();
                // Shape the buffers (first calls may allocate).
                for k in 0..3 {
                    solver.solve_into(&tensions(k), &w, &mut sol).unwrap();
                    solver
                        .compute_into(
                            JacobianMethod::DerivativePropagation,
                            &tensions(k),
                            &w,
                            &mut jac,
                        )
                        .unwrap();
                }
                let before = allocations();
                let mut iterations = 0;
                for k in 3..23 {
                    solver.solve_into(&tensions(k), &w, &mut sol).unwrap();
                    iterations += sol.iterations;
                    solver
                        .compute_into(
                            JacobianMethod::DerivativePropagation,
                            &tensions(k),
                            &w,
                            &mut jac,
                        )
                        .unwrap();
                }
                let n = allocations() - before;
                assert_eq!(
                    n, 0,
                    "{kind:?} {integrator:?} f = {force:?}: {n} allocations"
                );
                assert!(force == Vector3::zeros() || iterations > 0);
            }
        }
    }
}
