//! Small one-dimensional minimisation, shared by the fits in `camera` and `validate`.

/// The minimiser of `f` on `[a, b]` by golden-section search in `iterations` steps (f must be
/// unimodal there); returns the bracket's midpoint.
pub fn golden_section_min(
    f: impl Fn(f64) -> f64,
    mut a: f64,
    mut b: f64,
    iterations: usize,
) -> f64 {
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..iterations {
        let c = b - g * (b - a);
        let d = a + g * (b - a);
        if f(c) < f(d) {
            b = d
        } else {
            a = c
        }
    }
    0.5 * (a + b)
}

#[cfg(test)]
mod tests {
    #[test]
    fn finds_a_parabola_minimum() {
        let x = super::golden_section_min(|x| (x - 1.25).powi(2), -3.0, 4.0, 80);
        assert!((x - 1.25).abs() < 1e-9);
    }
}
