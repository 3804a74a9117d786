//! The process's own memory use, as benches and training report it.

/// Peak resident memory of this process (Linux's `VmHWM`), in MB; `None` elsewhere.
pub fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

#[cfg(test)]
mod tests {
    #[test]
    #[cfg(target_os = "linux")]
    fn the_peak_covers_a_buffer_just_touched() {
        let buffer = vec![1u8; 64 << 20];
        let peak = super::peak_rss_mb().expect("Linux reports VmHWM");
        assert!(peak >= 64.0, "peak {peak} MB after touching 64 MB");
        assert_eq!(buffer.iter().map(|&b| u64::from(b)).sum::<u64>(), 64 << 20);
    }
}
