//! Memory estimates, checked before a model is built: a case (or benchmark) whose estimate exceeds
//! the memory this machine has available is refused with the figures, instead of aborting in an
//! allocation. One estimate per representation, each a lower bound (what the model and its solver
//! need at least), so a refusal is certain to be right; imports nothing of the crate.

/// Bytes the fiber geometry needs per centerline point: the point (24 B) and what building and
/// checking the set keep beside it (the overlap check's boxes, the built fiber of a generator).
pub fn geometry_bytes(points: f64) -> f64 {
    64.0 * points
}

/// Bytes a beam model of `segments` segments needs at least: nodes, frames and state, the sparse
/// tangent (≈ 72 nonzeros per segment) and its Cholesky factor. `fibermech bench line` measures
/// 5.7 kB per segment at 20 000 segments (peak resident memory); 4 kB is the lower bound used.
pub fn line_bytes(segments: f64) -> f64 {
    4.0e3 * segments
}

/// Bytes a particle model of `particles` spheres (and about as many bonds) needs at least: the
/// particle state, the bonds, neighbour lists and the sparse static tangent or conductance
/// matrix with its factor. 1 kB per particle is a lower bound (the 6 × 6 tangent blocks of one
/// particle's row alone take several kB).
pub fn particle_bytes(particles: f64) -> f64 {
    1.0e3 * particles
}

/// Resets the peak resident memory of this process to its current resident memory (Linux ≥ 4.0:
/// writing `5` to /proc/self/clear_refs); `false` where that is not possible.
pub fn reset_peak_resident() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// Peak resident memory of this process since the start or the last [`reset_peak_resident`]
/// (bytes): `VmHWM` of /proc/self/status; `None` where it cannot be read.
pub fn peak_resident_bytes() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

/// Memory this machine has available (bytes): `MemAvailable` of /proc/meminfo, else `MemTotal`;
/// `None` where neither can be read (then nothing is refused).
pub fn available_bytes() -> Option<f64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let field = |name: &str| {
        info.lines()
            .find(|l| l.starts_with(name))
            .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
            .map(|kb| kb * 1024.0)
    };
    field("MemAvailable:").or_else(|| field("MemTotal:"))
}

/// `Err` with the figures when `bytes` (what `what` needs) exceeds the available memory:
/// "needs ≈ 24 GB (…), this machine has 23 GB available".
pub fn check_fits(bytes: f64, what: &str) -> Result<(), String> {
    match available_bytes() {
        Some(available) if !(bytes <= available) => Err(format!(
            "needs ≈ {} ({what}), this machine has {} available",
            gigabytes(bytes),
            gigabytes(available)
        )),
        _ => Ok(()),
    }
}

/// `bytes` as "24 GB" (or "2.4e3 GB" beyond a terabyte).
fn gigabytes(bytes: f64) -> String {
    let gb = bytes / 1e9;
    if gb < 10.0 {
        format!("{gb:.1} GB")
    } else if gb < 1e3 {
        format!("{gb:.0} GB")
    } else {
        format!("{gb:.1e} GB")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_billion_segments_do_not_fit_and_a_thousand_do() {
        let e = check_fits(geometry_bytes(1e9) + line_bytes(1e9), "1e9 segments").unwrap_err();
        assert!(e.contains("GB") && e.contains("available"), "{e}");
        assert!(check_fits(line_bytes(1e3), "1e3 segments").is_ok());
        assert!(check_fits(f64::INFINITY, "inf").is_err());
        assert_eq!(gigabytes(24e9), "24 GB");
    }
}
