//! What BENCHMARKS.md measures: one [`Area`] per section, each a few [`Step`]s, each one
//! benchmark command with the arguments of the published (full) run and of the quick run.
//!
//! The quick run keeps every table's shape (the same columns, fewer rows, shorter runs) so a
//! change that breaks a benchmark shows in minutes; its figures are not published. Arguments
//! may name `{img}` (where pictures go: docs/img for the full run, the quick run's own
//! directory otherwise) and `{scratch}` (a directory for a run's by-products).

/// How a step's benchmark hands over its result.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Output {
    /// Markdown on stdout.
    Markdown,
    /// Plain text on stdout, shown as a code block.
    Text,
}

/// One benchmark command of an area.
#[derive(Clone, Copy, Debug)]
pub struct Step {
    /// Binary name, next to the report binary (`shared-intent` is the product itself).
    pub bin: &'static str,
    pub full: &'static [&'static str],
    pub quick: &'static [&'static str],
    pub output: Output,
    /// Starts real-time pipelines: runs under the machine-wide pipeline lock, so that no
    /// test or other benchmark runs a pipeline beside it.
    pub pipeline: bool,
    /// Needs Python with numpy (`SHARED_INTENT_PYTHON`).
    pub python: bool,
    /// A sentence shown above the step's table: what it measures.
    pub what: &'static str,
}

/// One section of BENCHMARKS.md.
#[derive(Clone, Copy, Debug)]
pub struct Area {
    /// Name for `--only` and the results' file names.
    pub id: &'static str,
    pub title: &'static str,
    /// The section's opening paragraph: what is measured and how to read it (no figures:
    /// every figure comes from a step's output).
    pub about: &'static str,
    pub steps: &'static [Step],
}

const fn step(
    bin: &'static str,
    full: &'static [&'static str],
    quick: &'static [&'static str],
) -> Step {
    Step {
        bin,
        full,
        quick,
        output: Output::Markdown,
        pipeline: false,
        python: false,
        what: "",
    }
}

impl Step {
    const fn text(mut self) -> Self {
        self.output = Output::Text;
        self
    }
    const fn pipeline(mut self) -> Self {
        self.pipeline = true;
        self
    }
    const fn python(mut self) -> Self {
        self.python = true;
        self
    }
    const fn what(mut self, what: &'static str) -> Self {
        self.what = what;
        self
    }
}

/// Every area, in the order of BENCHMARKS.md.
pub const AREAS: &[Area] = &[
    Area {
        id: "model",
        title: "Behaviour model on LASA handwriting",
        about: "The published SEDS protocol on the 17 single-pattern LASA shapes (the published \
                figures are over all 26): demonstrations 1-4 train, \
                5-7 test, every 2nd sample. vRMSE is the velocity error in mm/s, ė the mean \
                direction error (1 − cos); every model must be stable (max eigenvalue of the \
                stability condition below 0) with every grid rollout converging. Rows marked \
                *published* are the papers' figures on the same protocol, for reference.",
        steps: &[step(
            "lasa_learners",
            &[],
            &[
                "--only",
                "Angle,Spoon,Worm",
                "--folds",
                "3",
                "--direction-feature",
                "0.5",
                "--schedule-scale",
                "2.5",
            ],
        )
        .what(
            "SEDS (the default learner) and LPV-DS side by side, K by BIC up to 15. \
                 LPV-DS's settings are chosen by leave-shapes-out cross-validation: each shape \
                 is reported with the setting chosen on the other folds, never on itself. \
                 (`target/release/lasa` gives SEDS's per-shape path distances and options.)",
        )],
    },
    Area {
        id: "prediction",
        title: "Goal prediction",
        about: "The paper's scenarios with the simulated user (accuracy = share of steps whose \
                most probable goal is the true one; lag = steps from a change of goal until the \
                prediction follows), and real human motion from LASA (three goals, one the \
                shape's end). The time per predictor step is under Scaling.",
        steps: &[
            step("intent_study", &[], &["--seeds", "1"]).what(
                "The paper's study: its scenarios, the memory-based cost, the window length.",
            ),
            step("intent_learners", &[], &["--only", "Angle,Spoon"]).what(
                "Real human motion: every predictor on LASA models from both learners (LPV-DS \
                 with its defaults; the likelihood predictor with the setting cross-validation \
                 chose on the other shapes).",
            ),
        ],
    },
    Area {
        id: "study",
        title: "Closed-loop assistance study",
        about: "Simulated operators modelled on human motor control (docs/operators.md: \
                minimum-jerk reaches timed by Fitts' law through a via point that carries \
                their style, signal-dependent motor noise, tremor, a visual delay, \
                intermittent re-planning, corrections against the assistance; `degraded` on \
                a laggy, corrupted device) steer the robot under seven conditions on five \
                scenes; each operator's model is learned from its own unassisted \
                demonstrations. `default` is exactly what `run` does. The default was chosen \
                by the search below on the training scenes (two-bins, collinear, \
                unintended-right) with the `novice` only, on another seed, with the clutter \
                scene shelf-32 as a constraint (wrong-goal ≤ 5 %, time ≤ 1.1× none); table-4, \
                unknown-goal and \
                the `expert` and `degraded` profiles are held out. Intervals \
                are 95 % (Wilson for rates, Student's t for means); time, effort, path, \
                submovements and placement are over the successful trials, the ratios are \
                each trial against the same trial unassisted. The lines after the table \
                check the issue's claims for `default`.",
        steps: &[
            step("study_search", &[], &["--trials", "5"]).what(
                "The search that chose the default predictor and arbitration: every candidate \
                 on the training scenes with the novice (seed 1001), sorted by the criterion \
                 fixed before it ran (wrong-goal ≤ 5 % and success ≥ none on every training \
                 scene and on shelf-32, and there at most 1.1× the unassisted time; then the \
                 smallest mean of the time and effort ratios on the training scenes); the best 6 and \
                 the best of each predictor × arbitration are listed. The predictors are SDD, \
                 SPD and the likelihood with and without its speed evidence (speed σ) and its \
                 \"none of the goals\" rival (none prior); the agreement grid adds the plan's \
                 lead over the operator, the clearance the predicted goal needs from its \
                 nearest neighbour for the lead to act, and the bound of the approach speed to \
                 the neighbourhood of the goal (near; docs/design-notes.md).",
            ),
            step(
                "study_search",
                &["--evidence-weight", "0.07", "--trials", "30"],
                &["--trials", "5", "--evidence-weight", "0.07"],
            )
            .what(
                "The same search (30 trials per scene) with the likelihood calibrated (evidence weight β = 0.07, the \
                 clutter report's choice, \"Goal-rich scenes\"): not the default, because its \
                 best candidate scores worse on the criterion than the best with the code's β \
                 above (docs/design-notes.md).",
            ),
            step("shared-intent", &["study"], &["study", "--trials", "5"])
                .text()
                .what("`shared-intent study` on its embedded defaults (seed 1)."),
            step(
                "shared-intent",
                &[
                    "study",
                    "--pipeline",
                    "3",
                    "--conditions",
                    "none,default,sdd",
                ],
                &["study", "--pipeline", "1", "--conditions", "none,default"],
            )
            .pipeline()
            .what(
                "The first trials of two-bins with the novice through the real four-process \
                 pipeline (infer loading the novice's learned model), each beside the same \
                 trial in process and its twin: the trial in process with what the pipeline \
                 could not know (the operator's first command), did not have in time (the \
                 intents its log flags stale) and the pipeline's own clock from its log (pose \
                 stamps, command arrivals, which robot state each pose saw). The twin must \
                 match; the study's own trial is reported, since one sample's difference can \
                 move a closed loop far (SDD with the paper's arbitration, the most sensitive \
                 loop, most of all).",
            ),
        ],
    },
    Area {
        id: "clutter",
        title: "Goal-rich scenes",
        about: "Scenes with 8 to 128 candidate goals (grids at 10 to 5 cm, a three-shelf rack, \
                objects strewn at random 5 cm apart): every predictor along unassisted reaches \
                of the novice, and the closed-loop study in the same scenes. Which scenes \
                chose what: the default predictor and arbitration were chosen on the study's \
                training scenes (two-bins, collinear, unintended-right) with shelf-32 as a \
                constraint of that search (its wrong-goal rate and time, \"Closed-loop \
                assistance study\"), so shelf-32's closed-loop figures are not held out; those \
                of the other clutter scenes are. The likelihood's evidence weight β is chosen \
                below on grid-8, grid-16 and shelf-32 (marked *) and reported on the others.",
        steps: &[
            step("clutter", &[], &["--scenes", "grid-8", "--reaches", "4"]).what(
                "Every predictor along 48 unassisted reaches per scene (model from 12 others): \
                 top-1 and top-3 accuracy at fractions of the time to arrival, when the \
                 prediction settles, the expected calibration error of P(best), the share of \
                 samples confident (c > 0.5) and wrong, and the reliability table of the \
                 largest scene.",
            ),
            step(
                "shared-intent",
                &[
                    "study",
                    "--operator",
                    "novice",
                    "--scene",
                    "grid-8,grid-16,grid-32,grid-64,grid-128,shelf-32,random-32",
                    "--conditions",
                    "none,sdd,spd,likelihood,default",
                ],
                &[
                    "study",
                    "--operator",
                    "novice",
                    "--scene",
                    "grid-8",
                    "--trials",
                    "3",
                ],
            )
            .text()
            .what(
                "The closed-loop study with the novice in the clutter scenes (seed 1, 100 \
                 trials each; the memory and hindsight peers, which the main study shows, \
                 left out).",
            ),
        ],
    },
    Area {
        id: "obstacles",
        title: "Obstacles",
        about: "The study's scenes with a ball across the operator's way (collinear-obstacle: \
                on the straight line to the true goal; two-bins-obstacle: in the way of the \
                right-hand reaches; table-4-obstacle: between the starts and the goals), each \
                beside the same scene without it, trial for trial (same starts, targets and \
                operator seeds). The operator steers round what it sees (a via point moved \
                out, docs/operators.md); the plan p_T is modulated round the ball's 2 cm \
                margin (Khansari-Zadeh & Billard, `assist::plan_around`, as `infer` plans); \
                the robot's command is held out of the margin by the fixture, as the \
                actuator holds it. `coll` counts trials in which the robot entered the ball \
                itself, `held` the steps per trial the fixture held a command back. SDD, \
                SPD and the likelihood score the goals against the same modulated field \
                (docs/design-notes.md). Nothing was tuned on these scenes.",
        steps: &[step(
            "shared-intent",
            &[
                "study",
                "--scene",
                "collinear,collinear-obstacle,two-bins,two-bins-obstacle,table-4,table-4-obstacle",
                "--trials",
                "200",
                "--obstacle-table",
            ],
            &[
                "study",
                "--scene",
                "collinear,collinear-obstacle",
                "--trials",
                "3",
                "--obstacle-table",
            ],
        )
        .what(
            "Every profile and condition, 200 trials per scene (seed 1), over the three obstacle \
             scenes: collisions with the fixture in any condition, the same trials without it \
             (the ablation: only the operator and the plan go round the ball), and the \
             default's success and wrong-goal rate beside the same scenes without the ball \
             (means over the three scenes; the issue asks for each within 3 points). \
             `study --scene … --trials 200` prints every condition's figures, with `coll` and \
             `held` columns.",
        )],
    },
    Area {
        id: "adaptation",
        title: "Online adaptation",
        about: "`run --adapt` / `[infer] adapt`: a worker beside infer cuts the user's motion \
                into approaches (ended by a dwell within 2 cm of a goal), refits the SEDS model \
                on the newest 16 topped up with the current model's rollouts, and swaps a \
                refit in only after it passes the stability and convergence check \
                (docs/design-notes.md). The curve starts from the embedded default model (cold \
                start) and is set beside a model learned offline from 8 of the operator's \
                demonstrations; accuracy is the fraction of steps whose best goal is the \
                operator's, effort and time are the `default` assistance's over none. The pace \
                of the learned velocities was chosen on two-bins, collinear and \
                unintended-right, so the figures here are table-4's, held out from that choice \
                (`study --adapt` without `--scene` runs all four).",
        steps: &[
            step(
                "shared-intent",
                &[
                    "study",
                    "--adapt",
                    "--scene",
                    "table-4",
                    "--trials",
                    "100",
                    "--repeats",
                    "96",
                ],
                &[
                    "study",
                    "--adapt",
                    "--operator",
                    "novice",
                    "--scene",
                    "two-bins",
                    "--trials",
                    "3",
                    "--repeats",
                    "2",
                ],
            )
            .what(
                "Every profile on table-4, 100 trials per point (seed 1), \
                 the mean of 96 practice streams, each with its own practice reaches and its \
                 own offline model (96 because the adapted − offline difference varies by \
                 up to 0.09 (one SD) per stream: the 95 % interval of the mean is then about \
                 ±0.02): \
                 the operator makes its practice reaches assisted by the model of the moment, \
                 and each checkpoint's model is evaluated on the same trials.",
            ),
            step(
                "shared-intent",
                &[
                    "study",
                    "--adapt",
                    "--practice",
                    "none",
                    "--scene",
                    "table-4",
                    "--trials",
                    "100",
                    "--repeats",
                    "96",
                ],
                &[
                    "study",
                    "--adapt",
                    "--practice",
                    "none",
                    "--operator",
                    "novice",
                    "--scene",
                    "two-bins",
                    "--trials",
                    "3",
                    "--repeats",
                    "2",
                ],
            )
            .what(
                "The control: the same practice streams made unassisted, so the learner sees \
                 what an offline recording would. The difference from the curve above is what \
                 learning from assisted motion changes (a robot path the assistance bent \
                 towards the model of the moment, and the operator's corrections against it).",
            ),
            step("adapt_latency", &["--pairs", "3"], &["--pairs", "1", "--reaches", "3"])
                .pipeline()
                .what(
                    "The hot path's cost: 10 recorded reaches through the four services at 1 kHz, \
                     `adapt` off and on back to back; with it on every approach triggers a \
                     refit on the two cores the services share.",
                ),
        ],
    },
    Area {
        id: "pipeline",
        title: "Pipeline latency",
        about: "The four services (publish → infer → blend → actuate) on iceoryx2 shared \
                memory, end to end from the pose's stamp to the actuator's receipt, per hop, \
                in the default wait and the two extremes (every mode, and the default with one \
                priority for all stages, are under Transports). `auto` is the default: the \
                hybrid wait at real-time priority, each stage above the stages it feeds, where \
                the system grants it, else the event wait.",
        steps: &[
            step(
                "pipeline",
                &[
                    "--duration",
                    "10",
                    "--modes",
                    "auto,event,spin",
                    "--repeat",
                    "3",
                ],
                &["--duration", "1", "--modes", "auto,event"],
            )
            .pipeline()
            .what("1 kHz, 4 goals, SDD."),
            step("shared-intent", &["run"], &["run", "--duration", "2"])
                .text()
                .pipeline()
                .what("The main job, `shared-intent run`, on its embedded defaults."),
        ],
    },
    Area {
        id: "arm",
        title: "The arm: the Rust Panda and PyBullet's",
        about: "`actuate`'s Franka Panda (`[actuate] robot = \"panda\"`: Franka's DH chain and \
                joint limits, damped least squares with the orientation held, a jerk-limited \
                motion law, a synchronised controlled stop) against PyBullet's Panda from its \
                URDF (`examples/pybullet/panda_robot.py`, the independent robot), and the \
                pipeline's commands on each robot. The arm follows velocities, so an offset \
                from the commanded path that a limit caused stays until a wall of the \
                workspace box takes both up again: p50 is the usual error, p99 and max the \
                offsets. Needs Python with pybullet and iceoryx2 (`bash .ci/run` makes one).",
        steps: &[
            step(
                "arm",
                &["--duration", "10"],
                &["--duration", "2", "--configurations", "50"],
            )
            .pipeline()
            .python()
            .what("Kinematics, stops, and `run` for 10 s with each robot (50 Hz, simulated user)."),
            step(
                "shared-intent",
                &[
                    "study",
                    "--robot",
                    "panda",
                    "--trials",
                    "30",
                    "--conditions",
                    "none,default",
                ],
                &[
                    "study",
                    "--robot",
                    "panda",
                    "--trials",
                    "3",
                    "--conditions",
                    "none,default",
                ],
            )
            .text()
            .what(
                "The closed-loop study on the Rust Panda (`study --robot panda`, seed 1, every \
                 profile and scene, unassisted and `run`'s default): each scene at the first \
                 site of the fixed search list from which the arm reaches every start, spread \
                 corner and goal with 5 cm to spare (the sites are listed above the table). \
                 Set it beside the study on the point (\"Closed-loop assistance study\").",
            ),
            step(
                "shared-intent",
                &[
                    "study",
                    "--pipeline",
                    "3",
                    "--robot",
                    "pybullet",
                    "--scene",
                    "two-bins,table-4",
                    "--conditions",
                    "none,default",
                ],
                &[
                    "study",
                    "--pipeline",
                    "1",
                    "--robot",
                    "pybullet",
                    "--scene",
                    "table-4",
                    "--conditions",
                    "none,default",
                ],
            )
            .pipeline()
            .python()
            .what(
                "The first trials of two-bins and table-4 with the novice through publish, \
                 infer and blend with PyBullet's Panda in actuate's place at the scene's site, \
                 each beside the same trial in process on the Rust Panda (two arms, two \
                 physics: no twin, the differences are reported). Every trial must reach the \
                 study's verdicts with every command taken, none refused and no joint beyond \
                 a limit.",
            ),
            step(
                "shared-intent",
                &[
                    "study",
                    "--pipeline",
                    "3",
                    "--scene",
                    "two-bins,table-4",
                    "--conditions",
                    "none,default",
                ],
                &[
                    "study",
                    "--pipeline",
                    "1",
                    "--scene",
                    "table-4",
                    "--conditions",
                    "none,default",
                ],
            )
            .pipeline()
            .what(
                "The same trials with actuate's point, for the prediction accuracy on the \
                 same seed (the arm moves the operator's closed loop, so the hand and the \
                 predictions differ a little).",
            ),
        ],
    },
    Area {
        id: "view",
        title: "The Foxglove view's cost",
        about: "The pipeline without a view, with `run --view` and Foxglove's own protocol \
                client (npm `@foxglove/ws-protocol` in Node) decoding every channel, and with \
                that client stalled (it stops reading its socket for 5 s from 1 s in): the \
                three in turn in each round, so the same drift of the machine falls on each, \
                and each round's p99 is compared with that round's own p99 without a view \
                (paired; the baseline's p99 alone moves by several times between rounds). \
                At these frames' size the sockets' buffers hold the whole stall, so the view's \
                per-client queue does not overflow here (the frame counts show it); the test \
                `view_foxglove::a_stalled_client_costs_the_pipeline_nothing` makes it \
                overflow with 128 goals at 100 frames/s. The view \
                is a read-only reader in its own process; its CPU is its process's (the \
                server's threads included), from its own summary line. Needs `npm ci` in \
                `tests/peers/foxglove` and the binary built with `--all-features`.",
        steps: &[step(
            "view",
            &["--duration", "10", "--repeat", "9"],
            &["--duration", "4"],
        )
        .pipeline()
        .what("1 kHz, 4 goals, view at 30 frames/s, nine rounds of 10 s.")],
    },
    Area {
        id: "transports",
        title: "Transports and the bare chain",
        about: "The same services over iceoryx2 (each wait mode), Unix sockets and TCP, beside \
                the floors measured in the same invocation: a bare iceoryx2 ping-pong, a UDS \
                ping-pong, and a bare four-process iceoryx2 chain (source → relay → relay → \
                sink) with yielding, event and spinning waits. Ratios are pipeline / floor in \
                the same repeat.",
        steps: &[step(
            "transports",
            &["--rates", "1000", "--duration", "10", "--repeat", "5"],
            &["--rates", "1000", "--duration", "1"],
        )
        .pipeline()
        .what("1 kHz, 4 goals, five rounds of 10 s.")],
    },
    Area {
        id: "scaling",
        title: "Scaling and the numpy reference",
        about: "Time of one predictor step against the number of goals, the window length N, \
                the model's components K and the dimension d; end to end against the number of \
                goals; and the Rust predictors against a straightforward numpy implementation \
                of the same equations, which they must agree with.",
        steps: &[
            step(
                "scaling",
                &["--img-dir", "{img}"],
                &[
                    "--samples",
                    "3",
                    "--rounds",
                    "1",
                    "--e2e-duration",
                    "1",
                    "--img-dir",
                    "{img}",
                ],
            )
            .pipeline()
            .what(
                "Per-step medians over repeated samples; the end-to-end sweep runs the pipeline.",
            ),
            step("spd_step", &[], &["--quick"]).what(
                "The SPD step at 8 to 128 goals in every build of its kernels this CPU runs \
                 (portable; AVX2+FMA, also with every goal's DTW exact, `spd.skip_below = 0`, \
                 where by default a goal whose cost bound keeps its probability below 1e-6 \
                 gets none; AVX-512, the rollouts on eight-lane vectors with sixteen goals in \
                 flight, bit for bit the AVX2 build's posterior, which the predictors choose where the CPU has it), \
                 alternating rounds of one run. Each step is timed on its own, clock reads included, so these \
                 figures sit a little above the batched ones of the sweep.",
            ),
            step("reference_speed", &[], &["--runs", "1", "--repeat", "5"])
                .python()
                .what("Rust against the numpy reference, same inputs, 8 goals."),
        ],
    },
    Area {
        id: "bridges",
        title: "Bridges: ROS 2 and two hosts over Zenoh",
        about: "What each bridge adds to a command's latency, measured beside the bare \
                transport in the same run (a plain DDS round trip; a bare Zenoh round trip), \
                and for Zenoh, accuracy under link delay and the safe stop when the link fails.",
        steps: &[
            step(
                "ros2_bridge",
                &["--rates", "200,1000", "--seconds", "10"],
                &["--rates", "200", "--seconds", "1"],
            )
            .pipeline()
            .what("ROS 2 (DDS) in and out, 4 goals."),
            step(
                "bridge",
                &[],
                &["--seconds", "1", "--rates", "200", "--delays-ms", "0,20"],
            )
            .pipeline()
            .what("Operator station → robot PC over Zenoh on one machine (two pipeline prefixes)."),
        ],
    },
    Area {
        id: "reliability",
        title: "Reliability under bad input",
        about: "Every bad-input case injected into the real services: what each receiver \
                counts, what the pipeline does, and that nothing non-finite or too fast \
                reaches a command.",
        steps: &[step("hardening", &[], &["--duration", "0.5"])
            .pipeline()
            .what("200 Hz, one pipeline per case.")],
    },
    Area {
        id: "soak",
        title: "Soak",
        about: "The pipeline at 1 kHz for a long run: samples lost, memory growth of each \
                service, and the latency over time.",
        steps: &[step(
            "soak",
            &[
                "--duration",
                "300",
                "--plot",
                "{img}/soak_latency.png",
                "--hdr-log",
                "{scratch}/soak.hlog",
            ],
            &[
                "--duration",
                "10",
                "--plot",
                "{img}/soak_latency.png",
                "--hdr-log",
                "{scratch}/soak.hlog",
            ],
        )
        .pipeline()
        .what("1 kHz, 4 goals, five minutes.")],
    },
];

/// The areas named in `only` (comma-separated ids), or all; an unknown id is an error that
/// lists the known ones.
pub fn select(only: Option<&str>) -> Result<Vec<&'static Area>, String> {
    let Some(only) = only else {
        return Ok(AREAS.iter().collect());
    };
    only.split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|id| {
            AREAS.iter().find(|a| a.id == id).ok_or_else(|| {
                let known: Vec<_> = AREAS.iter().map(|a| a.id).collect();
                format!("unknown area `{id}` (known: {})", known.join(", "))
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_unique_and_selectable() {
        let mut ids: Vec<_> = AREAS.iter().map(|a| a.id).collect();
        ids.sort_unstable();
        ids.dedup();
        assert_eq!(ids.len(), AREAS.len());
        assert_eq!(select(Some("soak,model")).map(|v| v.len()), Ok(2));
        assert!(select(Some("nope")).unwrap_err().contains("known: model"));
    }
}
