//! The imperative shell: iceoryx2 ports, wait strategies, latency budgets, shutdown.
