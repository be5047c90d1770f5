//! Layout conversions (used by the Python bindings) between the core's flat arrays (x fastest: `i + s0·(j + s1·k)`) and
//! C-ordered NumPy arrays indexed `[i, j, k]` (k fastest).

/// Core layout → C order `[i][j][k]`.
pub fn to_c_order(data: &[f32], s: [usize; 3]) -> Vec<f32> {
    let mut out = vec![0.0f32; data.len()];
    for k in 0..s[2] {
        for j in 0..s[1] {
            let row = s[0] * (j + s[1] * k);
            for i in 0..s[0] {
                out[(i * s[1] + j) * s[2] + k] = data[row + i];
            }
        }
    }
    out
}

/// C order `[i][j][k]` → core layout.
pub fn from_c_order(src: &[f32], s: [usize; 3], out: &mut [f32]) {
    for k in 0..s[2] {
        for j in 0..s[1] {
            let row = s[0] * (j + s[1] * k);
            for i in 0..s[0] {
                out[row + i] = src[(i * s[1] + j) * s[2] + k];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn c_order_round_trip_is_identity_and_indexes_ijk() {
        let s = [3, 4, 5];
        let core: Vec<f32> = (0..60).map(|x| x as f32).collect();
        let c = to_c_order(&core, s);
        // Element (i=2, j=1, k=3) of the core layout sits at 2 + 3·(1 + 4·3).
        assert_eq!(c[(2 * 4 + 1) * 5 + 3], (2 + 3 * (1 + 4 * 3)) as f32);
        let mut back = vec![0.0; 60];
        from_c_order(&c, s, &mut back);
        assert_eq!(back, core);
    }
}
