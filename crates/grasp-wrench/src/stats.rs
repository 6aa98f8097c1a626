//! Summary statistics of samples, one definition for the whole workspace: non-finite values are
//! ignored, an empty (or all-NaN) sample has no statistic (`None`), an even-length median is the
//! mean of the two middle values, and quantiles interpolate linearly between order statistics
//! (type 7 of Hyndman & Fan, R's and numpy's default).

/// The finite values, sorted.
fn sorted(v: &[f64]) -> Vec<f64> {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    s.sort_by(f64::total_cmp);
    s
}

/// The `p`-quantile (`0 ≤ p ≤ 1`) of the finite values, linearly interpolated.
pub fn quantile(v: &[f64], p: f64) -> Option<f64> {
    let s = sorted(v);
    if s.is_empty() || !(0.0..=1.0).contains(&p) {
        return None;
    }
    let h = (s.len() - 1) as f64 * p;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    Some(s[lo] + (h - lo as f64) * (s[hi] - s[lo]))
}

/// The median of the finite values.
pub fn median(v: &[f64]) -> Option<f64> {
    quantile(v, 0.5)
}

/// The interquartile range of the finite values.
pub fn iqr(v: &[f64]) -> Option<f64> {
    Some(quantile(v, 0.75)? - quantile(v, 0.25)?)
}

/// The mean of the finite values.
pub fn mean(v: &[f64]) -> Option<f64> {
    let (n, s) = v
        .iter()
        .filter(|x| x.is_finite())
        .fold((0usize, 0.0), |(n, s), x| (n + 1, s + x));
    (n > 0).then(|| s / n as f64)
}

/// The mean and the sample standard deviation (n − 1; 0 for one value) of the finite values.
pub fn mean_std(v: &[f64]) -> Option<(f64, f64)> {
    let m = mean(v)?;
    let f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if f.len() < 2 {
        return Some((m, 0.0));
    }
    let var = f.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (f.len() - 1) as f64;
    Some((m, var.sqrt()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn definitions() {
        assert_eq!(median(&[]), None);
        assert_eq!(median(&[f64::NAN]), None);
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), Some(2.5));
        assert_eq!(median(&[1.0, f64::NAN, 3.0, f64::INFINITY]), Some(2.0));
        // numpy.percentile([1, 2, 3, 4], [25, 75]) = [1.75, 3.25]
        assert_eq!(quantile(&[1.0, 2.0, 3.0, 4.0], 0.25), Some(1.75));
        assert_eq!(iqr(&[1.0, 2.0, 3.0, 4.0]), Some(1.5));
        assert_eq!(quantile(&[1.0], 1.5), None);
        assert_eq!(mean(&[1.0, 2.0, f64::NAN]), Some(1.5));
        let (m, s) = mean_std(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]).unwrap();
        assert_eq!(m, 5.0);
        assert!((s - 2.138_089_935_299_395).abs() < 1e-12);
        assert_eq!(mean_std(&[3.0]), Some((3.0, 0.0)));
    }
}
