//! A reader of `PREFIX/command` in a thread of the test, as a foreign process would read it:
//! every command with the time it was seen.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use ipc_types::{Command, Topic};
use shared_intent::runtime::clock::monotonic_ns;
use shared_intent::runtime::iceoryx::ports::Ports;
use shared_intent::services::PipelineConfig;

pub struct CommandTap {
    seen: Arc<Mutex<Vec<(u64, Command)>>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl CommandTap {
    pub fn start(prefix: &str) -> Self {
        let seen = Arc::new(Mutex::new(Vec::new()));
        let stop = Arc::new(AtomicBool::new(false));
        let (prefix, s, st) = (prefix.to_string(), seen.clone(), stop.clone());
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let thread = std::thread::spawn(move || {
            let ports = Ports::new(&prefix, "test_tap", PipelineConfig::default().queue_depth)
                .expect("tap node");
            let sub = ports
                .subscriber::<Command>(Topic::Command, false)
                .expect("tap subscriber");
            let _ = ready_tx.send(());
            while !st.load(Ordering::Relaxed) {
                while let Some(c) = sub.receive().expect("tap receive") {
                    s.lock().expect("tap lock").push((monotonic_ns(), c));
                }
                std::thread::sleep(Duration::from_millis(1));
            }
        });
        ready_rx
            .recv_timeout(Duration::from_secs(10))
            .expect("tap ready");
        Self {
            seen,
            stop,
            thread: Some(thread),
        }
    }

    /// Commands received after `since_ns`.
    pub fn after(&self, since_ns: u64) -> Vec<(u64, Command)> {
        let seen = self.seen.lock().expect("tap lock");
        seen.iter()
            .filter(|(t, _)| *t > since_ns)
            .copied()
            .collect()
    }

    /// Every command seen so far, with its receive time.
    pub fn all(&self) -> Vec<(u64, Command)> {
        self.seen.lock().expect("tap lock").clone()
    }
}

impl Drop for CommandTap {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
