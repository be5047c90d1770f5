//! Helpers shared by the integration tests.
#![allow(dead_code)]
use fiberflow_core::grid::{Boundary, DomainBoundaries, Face, MacVelocity};

pub mod channel;
pub mod contact;

/// All faces periodic.
pub fn periodic_all() -> DomainBoundaries {
    let mut bc = DomainBoundaries::closed();
    for f in Face::ALL {
        bc.set(f, Boundary::Periodic);
    }
    bc
}

/// Read a two-column CSV (skipping `#` comments and a header), returning the numeric rows.
pub fn read_csv(text: &str) -> Vec<Vec<f64>> {
    text.lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .filter_map(|l| {
            let v: Result<Vec<f64>, _> = l.split(',').map(|x| x.trim().parse::<f64>()).collect();
            v.ok()
        })
        .collect()
}

/// RMS difference of two velocity fields over every face, relative to `peak` (m/s).
pub fn rms_difference(a: &MacVelocity, b: &MacVelocity, peak: f64) -> f64 {
    let (mut sq, mut count) = (0.0f64, 0usize);
    for c in 0..3 {
        for (x, y) in a.c[c].iter().zip(&b.c[c]) {
            sq += ((x - y) as f64).powi(2);
            count += 1;
        }
    }
    (sq / count as f64).sqrt() / peak
}
