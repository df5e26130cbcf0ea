//! A one-line description of the host a figure was measured on: CPU model, how many CPUs
//! the process may use, memory, kernel. Read from /proc so it needs no tool.

/// `"Intel(R) Xeon(R) … · 2 CPUs · 24 GiB · Linux 6.8.0"`; parts that cannot be read are left out.
pub fn describe() -> String {
    let mut parts = Vec::new();
    if let Some(model) = cpu_model() {
        parts.push(model);
    }
    if let Ok(n) = std::thread::available_parallelism() {
        parts.push(format!("{n} CPUs"));
    }
    if let Some(gib) = memory_gib() {
        parts.push(format!("{gib:.0} GiB"));
    }
    if let Ok(release) = std::fs::read_to_string("/proc/sys/kernel/osrelease") {
        parts.push(format!("Linux {}", release.trim()));
    }
    parts.join(" · ")
}

fn cpu_model() -> Option<String> {
    let text = std::fs::read_to_string("/proc/cpuinfo").ok()?;
    text.lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split_once(':'))
        .map(|(_, v)| v.split_whitespace().collect::<Vec<_>>().join(" "))
}

fn memory_gib() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let kib: f64 = text
        .lines()
        .find(|l| l.starts_with("MemTotal:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()?;
    Some(kib / (1024.0 * 1024.0))
}

#[cfg(test)]
mod tests {
    #[test]
    fn names_the_cpus() {
        assert!(super::describe().contains("CPUs"), "{}", super::describe());
    }
}
