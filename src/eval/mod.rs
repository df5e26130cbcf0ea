//! Offline evaluation of goal predictors: scenarios, simulated users, metrics, plots. Never IPC.
