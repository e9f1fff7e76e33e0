//! Whether the processors this process may run on share one last-level cache (the field
//! update's choice of where its accumulators live, `fields.rs`). On a host whose two cores
//! sit on two core complexes (each its own L3) a cache line written by one core and read by
//! the other crosses between them; on a host whose cores share the L3 it does not, and work
//! spread over both cores costs no such crossing.
//!
//! Read on Linux from `/proc/self/status` (`Cpus_allowed_list`) and
//! `/sys/devices/system/cpu/cpuN/cache/indexK/{level,shared_cpu_list}`; unknown (`None`)
//! elsewhere or where those files are missing or unreadable. The answer changes only the
//! schedule, never a result (the field update gives the same bits either way). The bottom of
//! the crate's layering: depends on nothing in it.

use std::sync::OnceLock;

/// The CPUs of a Linux CPU list (`0-3,8,10-11`); `None` if it does not parse.
pub(crate) fn parse_cpu_list(s: &str) -> Option<Vec<usize>> {
    let mut cpus = Vec::new();
    for part in s.trim().split(',').filter(|p| !p.is_empty()) {
        match part.split_once('-') {
            Some((a, b)) => {
                let (a, b) = (a.trim().parse::<usize>().ok()?, b.trim().parse::<usize>().ok()?);
                if b < a || b - a > 1 << 16 {
                    return None;
                }
                cpus.extend(a..=b);
            }
            None => cpus.push(part.trim().parse().ok()?),
        }
    }
    (!cpus.is_empty()).then_some(cpus)
}

/// Whether one last-level cache holds all of `allowed`, from each CPU's list of the CPUs that
/// share its highest-level cache (`llc_of`; `None`: unknown). Every CPU must be known.
pub(crate) fn all_share(allowed: &[usize], llc_of: impl Fn(usize) -> Option<Vec<usize>>) -> Option<bool> {
    let first = *allowed.first()?;
    let shared = llc_of(first)?;
    for &c in allowed {
        // each CPU's own list is read too: a list that leaves one out is a separate cache
        if !shared.contains(&c) || !llc_of(c)?.contains(&first) {
            return Some(false);
        }
    }
    Some(true)
}

/// The CPUs sharing the highest-level cache of `cpu` (Linux sysfs).
fn llc_cpus(cpu: usize) -> Option<Vec<usize>> {
    let dir = format!("/sys/devices/system/cpu/cpu{cpu}/cache");
    let mut best: Option<(u32, Vec<usize>)> = None;
    for entry in std::fs::read_dir(dir).ok()?.flatten() {
        let p = entry.path();
        if !p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with("index")) {
            continue;
        }
        let Some(level) = std::fs::read_to_string(p.join("level"))
            .ok()
            .and_then(|s| s.trim().parse::<u32>().ok())
        else {
            continue;
        };
        let Some(list) = std::fs::read_to_string(p.join("shared_cpu_list"))
            .ok()
            .and_then(|s| parse_cpu_list(&s))
        else {
            continue;
        };
        if best.as_ref().is_none_or(|(l, _)| level > *l) {
            best = Some((level, list));
        }
    }
    best.map(|(_, list)| list)
}

/// The CPUs this process may run on (Linux `/proc/self/status`).
fn allowed_cpus() -> Option<Vec<usize>> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find_map(|l| l.strip_prefix("Cpus_allowed_list:"))?;
    parse_cpu_list(line)
}

/// Whether the CPUs this process may run on share one last-level cache (`None`: unknown).
/// Read once per process.
pub(crate) fn shared() -> Option<bool> {
    static SHARED: OnceLock<Option<bool>> = OnceLock::new();
    *SHARED.get_or_init(|| all_share(&allowed_cpus()?, llc_cpus))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_lists_parse_as_linux_writes_them() {
        assert_eq!(parse_cpu_list("0-1\n"), Some(vec![0, 1]));
        assert_eq!(parse_cpu_list("0-2,5,8-9"), Some(vec![0, 1, 2, 5, 8, 9]));
        assert_eq!(parse_cpu_list(" 7"), Some(vec![7]));
        assert_eq!(parse_cpu_list(""), None);
        assert_eq!(parse_cpu_list("3-1"), None);
        assert_eq!(parse_cpu_list("a"), None);
        assert_eq!(parse_cpu_list("0-"), None);
    }

    #[test]
    fn one_cache_for_all_allowed_cpus_or_not() {
        // two core complexes of four CPUs each
        let ccd = |c: usize| Some(if c < 4 { vec![0, 1, 2, 3] } else { vec![4, 5, 6, 7] });
        assert_eq!(all_share(&[0, 1], ccd), Some(true));
        assert_eq!(all_share(&[2, 3, 1], ccd), Some(true));
        assert_eq!(all_share(&[0, 4], ccd), Some(false));
        assert_eq!(all_share(&[5, 6, 7, 0], ccd), Some(false));
        // a CPU whose cache is unknown: unknown, unless an earlier one already differs
        let partly = |c: usize| (c != 1).then(|| vec![0, 1, 2, 3]);
        assert_eq!(all_share(&[0, 1], partly), None);
        assert_eq!(all_share(&[], ccd), None);
        // a list that names the other CPU one way only: not one cache
        let lopsided = |c: usize| Some(if c == 0 { vec![0, 1] } else { vec![1] });
        assert_eq!(all_share(&[0, 1], lopsided), Some(false));
    }
}
