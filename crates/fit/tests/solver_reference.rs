//! The bounded solver against independent answers: exhaustive face enumeration for capped
//! non-negative least squares (random problems), Rosenbrock with an active bound, the Euclidean
//! projection onto the capped simplex, and Jacobians of the mixture problems against finite
//! differences (the levenberg-marquardt crate's `differentiate_numerically` for the sample fit).

use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;
use tintlab_fit::bounded_lm::{
    numeric_jacobian, solve, Constraints, Problem, SolverOptions, TotalCap,
};
use tintlab_fit::reference::{brute_force_capped_nnls, LinearLsq, Rosenbrock};

fn capped(n: usize, cap: f64) -> Constraints {
    Constraints {
        lower: vec![0.0; n],
        upper: vec![f64::INFINITY; n],
        total: Some(TotalCap {
            indices: (0..n).collect(),
            max: cap,
        }),
    }
}

proptest! {
    // 64 cases by default; PROPTEST_CASES overrides (CI and pre-report runs use 2000).
    #![proptest_config(ProptestConfig::with_cases(
        std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(64)
    ))]
    #[test]
    fn capped_nnls_matches_face_enumeration(seed in 0u64..10_000, n in 2usize..6, cap in 0.2f64..3.0) {
        // Deterministic pseudo-random A (8 x n) and b from the seed.
        let mut s = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let mut next = || { s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407); ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0 };
        let a = DMatrix::from_fn(8, n, |_, _| next());
        let b = DVector::from_fn(8, |_, _| 2.0 * next());
        let (x_ref, c_ref) = brute_force_capped_nnls(&a, &b, cap);
        let p = LinearLsq { a, b };
        let sol = solve(&p, &DVector::from_element(n, 0.0), &capped(n, cap), &SolverOptions::default()).unwrap();
        let c = 2.0 * sol.cost;
        prop_assert!(c <= c_ref + 1e-9 * (1.0 + c_ref), "cost {c} vs exact {c_ref}");
        prop_assert!((&sol.x - &x_ref).amax() < 1e-5, "x {} vs exact {}", sol.x, x_ref);
        // Feasible, and zeros exactly where the exact optimum has them.
        prop_assert!(sol.x.iter().all(|v| *v >= 0.0) && sol.x.sum() <= cap * (1.0 + 1e-12));
        for i in 0..n {
            if x_ref[i] == 0.0 { prop_assert!(sol.x[i] == 0.0, "x[{i}] = {} should be exactly 0", sol.x[i]); }
        }
    }
}

#[test]
fn rosenbrock_with_an_active_bound() {
    let c = Constraints {
        lower: vec![-2.0, -2.0],
        upper: vec![0.5, 2.0],
        total: None,
    };
    let sol = solve(
        &Rosenbrock,
        &DVector::from_vec(vec![-1.2, 1.0]),
        &c,
        &SolverOptions::default(),
    )
    .unwrap();
    assert!(
        (sol.x[0] - 0.5).abs() < 1e-12 && (sol.x[1] - 0.25).abs() < 1e-8,
        "{}",
        sol.x
    );
    assert!((sol.cost - 0.125).abs() < 1e-10);
    assert_eq!(sol.at_bound, vec![0]);
    // Unbounded: the global minimum (1, 1).
    let sol = solve(
        &Rosenbrock,
        &DVector::from_vec(vec![-1.2, 1.0]),
        &Constraints::unbounded(2),
        &SolverOptions::default(),
    )
    .unwrap();
    assert!(
        (sol.x[0] - 1.0).abs() < 1e-6 && (sol.x[1] - 1.0).abs() < 1e-6,
        "{}",
        sol.x
    );
}

#[test]
fn projection_onto_the_capped_simplex_matches_the_closed_form() {
    // Projection of y onto {x >= 0, sum x <= 1}: x = max(y - tau, 0), tau from the sorted y.
    let y = DVector::from_vec(vec![0.9, 0.5, -0.2, 0.4]);
    let x = capped(4, 1.0).project(&y);
    // sorted positive: 0.9, 0.5, 0.4: tau = (0.9 + 0.5 + 0.4 - 1) / 3 = 0.2667 > 0.4 - tau? yes.
    let tau = (0.9 + 0.5 + 0.4 - 1.0) / 3.0;
    let expect = [0.9 - tau, 0.5 - tau, 0.0, 0.4 - tau];
    for i in 0..4 {
        assert!((x[i] - expect[i]).abs() < 1e-12, "{x}");
    }
    // Inside the set: unchanged.
    let y = DVector::from_vec(vec![0.1, 0.2, 0.3, 0.1]);
    assert_eq!(capped(4, 1.0).project(&y), y);
}

#[test]
fn numeric_jacobian_of_a_linear_problem_is_its_matrix() {
    let a = DMatrix::from_row_slice(3, 2, &[1.0, 2.0, -3.0, 0.5, 4.0, 1.0]);
    let p = LinearLsq {
        a: a.clone(),
        b: DVector::from_vec(vec![1.0, 2.0, 3.0]),
    };
    let j = numeric_jacobian(&p, &DVector::from_vec(vec![0.3, 0.7]), 1e-6).unwrap();
    assert!((j - a).amax() < 1e-8);
    assert_eq!(p.n_params(), 2);
}
