//! The wall-clock time a benchmark ran, as BENCHMARKS.md records it: UTC to the minute.

/// `"2026-12-15 06:25 UTC"`.
pub fn utc_minute() -> String {
    let rfc = humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string();
    // "2026-12-15T06:25:43Z" → date, hour and minute.
    match (rfc.get(..10), rfc.get(11..16)) {
        (Some(date), Some(hm)) => format!("{date} {hm} UTC"),
        _ => rfc,
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn is_a_utc_minute() {
        let s = super::utc_minute();
        assert_eq!(s.len(), "2026-12-15 06:25 UTC".len(), "{s}");
        assert!(s.ends_with(" UTC") && s.as_bytes()[4] == b'-', "{s}");
    }
}
