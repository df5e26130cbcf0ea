//! The one skip policy of the test suite. A test that needs something outside the repository
//! (a "peer": Python with the iceoryx2 binding, numpy, `setpriv`, root, a C compiler, the
//! shared LASA data) asks [`require_peer`] for it:
//!
//! * under CI (the environment variable `CI` set to anything but "", "0" or "false") a missing
//!   peer FAILS the test, naming what is missing and how to provide it: a green CI run has
//!   run every test;
//! * elsewhere the test skips, loudly: the message goes straight to the terminal (libtest
//!   does not capture it, so it shows on a pass too) and a line is appended to
//!   `<target dir>/test-skips.txt`, which `.ci/run` prints at the end.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// Whether this run is CI's, where nothing may be skipped.
pub fn under_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| !matches!(v.trim(), "" | "0" | "false" | "FALSE" | "False"))
}

/// The cargo target directory of this build (the test binaries' `<target>/<profile>/deps/..`).
pub fn target_dir() -> PathBuf {
    let exe = Path::new(super::EXE);
    exe.parent()
        .and_then(Path::parent)
        .map(Path::to_path_buf)
        .unwrap_or_else(std::env::temp_dir)
}

/// Where skipped tests are listed, one line each.
pub fn skips_file() -> PathBuf {
    target_dir().join("test-skips.txt")
}

/// `probe` found the peer (`Ok`) or says why not (`Err`). Returns the peer, or `None` to skip
/// (outside CI only; under CI a missing peer panics). `what` names the peer, `how_to_get` how
/// to provide it.
pub fn require_peer<T>(what: &str, how_to_get: &str, probe: Result<T, String>) -> Option<T> {
    let why = match probe {
        Ok(t) => return Some(t),
        Err(why) => why,
    };
    let test = std::thread::current()
        .name()
        .unwrap_or("<unnamed test>")
        .to_string();
    let binary = std::env::current_exe()
        .ok()
        .and_then(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .unwrap_or_default();
    let binary = binary.rsplit_once('-').map_or(binary.as_str(), |(b, _)| b);
    if under_ci() {
        panic!(
            "missing test peer: {what} ({why}). Provide it: {how_to_get}. \
             CI (the CI environment variable is set) runs every test, so this fails instead \
             of skipping."
        );
    }
    let line =
        format!("SKIPPED {binary}::{test}: {what} is missing ({why}); to run it: {how_to_get}\n");
    // Straight to the terminal, past libtest's capture: a skip must be seen on a pass too.
    let _ = std::io::stderr().write_all(line.as_bytes());
    if let Ok(mut f) = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(skips_file())
    {
        let _ = f.write_all(line.as_bytes());
    }
    None
}

/// The Python to use: `SHARED_INTENT_PYTHON`, else `python3`.
pub fn python_candidate() -> String {
    std::env::var("SHARED_INTENT_PYTHON").unwrap_or_else(|_| "python3".into())
}

/// Any Python 3 (`SHARED_INTENT_PYTHON`, else `python3`).
pub fn python() -> Option<String> {
    let py = python_candidate();
    require_peer(
        "Python 3",
        "install python3 or set SHARED_INTENT_PYTHON",
        python_probe(&py, "import ctypes, sys; assert sys.version_info >= (3,)"),
    )
}

/// A Python that can import numpy.
pub fn python_with_numpy() -> Option<String> {
    let py = python_candidate();
    require_peer(
        "Python with numpy",
        "set SHARED_INTENT_PYTHON to a Python with numpy, e.g. \
         `python3 -m venv V && V/bin/pip install iceoryx2==0.10.0 numpy` \
         (`bash .ci/run` does this)",
        python_probe(&py, "import numpy"),
    )
}

/// A Python with the official iceoryx2 binding at the version matching the crate (0.10.0).
/// Only `SHARED_INTENT_PYTHON` is considered: a system Python with some other iceoryx2 would
/// test the wrong binding.
pub fn python_with_iceoryx2() -> Option<String> {
    let probe = match std::env::var("SHARED_INTENT_PYTHON") {
        Err(_) => Err("SHARED_INTENT_PYTHON is not set".to_string()),
        Ok(py) => python_probe(
            &py,
            "import importlib.metadata as m, iceoryx2\n\
             v = m.version('iceoryx2')\n\
             assert v == '0.10.0', 'iceoryx2 ' + v + ' installed, 0.10.0 needed'",
        ),
    };
    require_peer(
        "Python with iceoryx2==0.10.0",
        "set SHARED_INTENT_PYTHON to a Python with it, e.g. \
         `python3 -m venv V && V/bin/pip install iceoryx2==0.10.0 numpy` \
         (`bash .ci/run` does this)",
        probe,
    )
}

/// A Python with PyBullet 3.2.7 (whose `franka_panda/panda.urdf` is the independent arm of
/// `tests/integration/pybullet_panda.rs`), numpy and the iceoryx2 binding at the crate's version. Only
/// `SHARED_INTENT_PYTHON` is considered, and the version is pinned: another PyBullet may ship
/// another Panda model, which would fail the comparison rather than the probe.
pub fn python_with_pybullet() -> Option<String> {
    let probe = match std::env::var("SHARED_INTENT_PYTHON") {
        Err(_) => Err("SHARED_INTENT_PYTHON is not set".to_string()),
        Ok(py) => python_probe(
            &py,
            "import importlib.metadata as m, os, numpy, pybullet, pybullet_data, iceoryx2\n\
             v = m.version('pybullet')\n\
             assert v == '3.2.7', 'pybullet ' + v + ' installed, 3.2.7 needed'\n\
             v = m.version('iceoryx2')\n\
             assert v == '0.10.0', 'iceoryx2 ' + v + ' installed, 0.10.0 needed'\n\
             urdf = os.path.join(pybullet_data.getDataPath(), 'franka_panda', 'panda.urdf')\n\
             assert os.path.isfile(urdf), urdf + ' is missing'",
        ),
    };
    require_peer(
        "Python with pybullet==3.2.7, numpy and iceoryx2==0.10.0",
        "set SHARED_INTENT_PYTHON to a Python with them, e.g. \
         `python3 -m venv V && V/bin/pip install pybullet==3.2.7 numpy iceoryx2==0.10.0` \
         (`bash .ci/run` does this)",
        probe,
    )
}

/// A Python with the `mcap` reader (1.6.0) and Google's `protobuf`, to read a recording's
/// Foxglove channels independently (`tests/peers/foxglove_mcap.py`). Only
/// `SHARED_INTENT_PYTHON` is considered, as for the other pinned peers.
pub fn python_with_mcap_protobuf() -> Option<String> {
    let probe = match std::env::var("SHARED_INTENT_PYTHON") {
        Err(_) => Err("SHARED_INTENT_PYTHON is not set".to_string()),
        Ok(py) => python_probe(
            &py,
            "import importlib.metadata as m, mcap.reader, google.protobuf\n\
             v = m.version('mcap')\n\
             assert v == '1.6.0', 'mcap ' + v + ' installed, 1.6.0 needed'",
        ),
    };
    require_peer(
        "Python with mcap==1.6.0 and protobuf",
        "set SHARED_INTENT_PYTHON to a Python with them, e.g. \
         `python3 -m venv V && V/bin/pip install mcap==1.6.0 protobuf==7.37.1` \
         (`bash .ci/run` does this)",
        probe,
    )
}

/// Runs `code` with `py`; Ok(py) if it exits 0, else why not.
fn python_probe(py: &str, code: &str) -> Result<String, String> {
    match Command::new(py)
        .args(["-c", code])
        .stdin(Stdio::null())
        .output()
    {
        Err(e) => Err(format!("cannot run {py}: {e}")),
        Ok(o) if o.status.success() => Ok(py.to_string()),
        Ok(o) => {
            let err = String::from_utf8_lossy(&o.stderr);
            let last = err.lines().last().unwrap_or("").trim().to_string();
            Err(format!("{py}: {last}"))
        }
    }
}

/// `setpriv` from util-linux, to drop capabilities.
pub fn setpriv() -> Option<()> {
    let probe = match Command::new("setpriv")
        .arg("--version")
        .stdin(Stdio::null())
        .output()
    {
        Ok(o) if o.status.success() => Ok(()),
        Ok(o) => Err(format!("setpriv --version exited with {}", o.status)),
        Err(e) => Err(format!("cannot run setpriv: {e}")),
    };
    require_peer(
        "setpriv (util-linux)",
        "install util-linux (`apt-get install util-linux`)",
        probe,
    )
}

/// Root, to run processes as another user.
pub fn root() -> Option<()> {
    // SAFETY: geteuid has no preconditions.
    let uid = unsafe { libc::geteuid() };
    require_peer(
        "root",
        "run the tests as root (CI does), e.g. `sudo -E cargo test --release --all-features --test integration AREA::`",
        if uid == 0 {
            Ok(())
        } else {
            Err(format!("running as uid {uid}"))
        },
    )
}

/// A C compiler: `CC`, else `cc`.
pub fn c_compiler() -> Option<String> {
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let probe = match Command::new(&cc)
        .arg("--version")
        .stdin(Stdio::null())
        .output()
    {
        Ok(o) if o.status.success() => Ok(cc.clone()),
        Ok(o) => Err(format!("{cc} --version exited with {}", o.status)),
        Err(e) => Err(format!("cannot run {cc}: {e}")),
    };
    require_peer(
        "a C compiler",
        "install one (`apt-get install gcc`) or set CC",
        probe,
    )
}

/// The full LASA handwriting set, `shared/datasets/lasa` in a directory above the checkout
/// (beside the clone in CI).
pub fn shared_lasa() -> Option<PathBuf> {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let found = repo
        .ancestors()
        .skip(1)
        .map(|a| a.join("shared/datasets/lasa"))
        .find(|p| p.is_dir());
    require_peer(
        "the LASA data set (shared/datasets/lasa)",
        "place the shared/ directory beside (or above) the checkout",
        found.ok_or_else(|| format!("no shared/datasets/lasa above {}", repo.display())),
    )
}

/// A Python with the Cyclone DDS binding at the version the ROS 2 tests use (11.0.1): the
/// independent DDS peer of the bridge.
pub fn python_with_cyclonedds() -> Option<String> {
    python_with_pinned("cyclonedds", "cyclonedds", "11.0.1")
}

/// A Python with the official Zenoh binding at the version matching the crate
/// (eclipse-zenoh 1.10.2), the independent peer of the two-host tests.
pub fn python_with_zenoh() -> Option<String> {
    python_with_pinned("zenoh", "eclipse-zenoh", "1.10.2")
}

/// A Python (only `SHARED_INTENT_PYTHON` is considered) where `import module` works and the
/// distribution `dist` is exactly `version`: a peer at another version may speak another
/// wire format, so it fails the probe rather than the test's checks.
fn python_with_pinned(module: &str, dist: &str, version: &str) -> Option<String> {
    let probe = match std::env::var("SHARED_INTENT_PYTHON") {
        Err(_) => Err("SHARED_INTENT_PYTHON is not set".to_string()),
        Ok(py) => python_probe(
            &py,
            &format!(
                "import importlib.metadata as m, {module}\n\
                 v = m.version('{dist}')\n\
                 assert v == '{version}', '{dist} ' + v + ' installed, {version} needed'"
            ),
        ),
    };
    require_peer(
        &format!("Python with {dist}=={version}"),
        &format!(
            "set SHARED_INTENT_PYTHON to a Python with it, e.g. \
             `python3 -m venv V && V/bin/pip install {dist}=={version}` (`bash .ci/run` does this)"
        ),
        probe,
    )
}

/// A Python with the MCAP readers the recording test checks against: `mcap` (the container)
/// and `rosbags` (ROS 2 CDR decoding without ROS). Only `SHARED_INTENT_PYTHON` is considered.
pub fn python_with_mcap_readers() -> Option<String> {
    let probe = match std::env::var("SHARED_INTENT_PYTHON") {
        Err(_) => Err("SHARED_INTENT_PYTHON is not set".to_string()),
        Ok(py) => python_probe(&py, "import mcap.reader, rosbags.typesys"),
    };
    require_peer(
        "Python with mcap and rosbags",
        "set SHARED_INTENT_PYTHON to a Python with them, e.g. \
         `python3 -m venv V && V/bin/pip install mcap==1.6.0 rosbags==0.11.9` \
         (`bash .ci/run` does this)",
        probe,
    )
}

/// Node.js (`SHARED_INTENT_NODE`, else `node`) with the npm packages of `tests/peers/foxglove`
/// installed (`npm ci` there): the Foxglove WebSocket client of the view's test. Returns the
/// node to run and the client script.
pub fn node_with_foxglove_client() -> Option<(String, PathBuf)> {
    let node = std::env::var("SHARED_INTENT_NODE").unwrap_or_else(|_| "node".into());
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/peers/foxglove");
    let probe = (|| {
        let o = Command::new(&node)
            .arg("--version")
            .stdin(Stdio::null())
            .output()
            .map_err(|e| format!("cannot run {node}: {e}"))?;
        if !o.status.success() {
            return Err(format!("{node} --version exited with {}", o.status));
        }
        // Loads what the client imports, at the versions package-lock.json pins.
        let check = "import('@foxglove/ws-protocol').then(() => import('protobufjs/ext/descriptor.js')).then(() => import('ws'))";
        let o = Command::new(&node)
            .args(["--input-type=module", "-e", check])
            .current_dir(&dir)
            .stdin(Stdio::null())
            .output()
            .map_err(|e| format!("cannot run {node}: {e}"))?;
        if !o.status.success() {
            let err = String::from_utf8_lossy(&o.stderr);
            let line = err
                .lines()
                .find(|l| l.contains("Error"))
                .unwrap_or("")
                .trim()
                .to_string();
            return Err(format!(
                "the npm packages of {} do not load: {line}",
                dir.display()
            ));
        }
        Ok((node.clone(), dir.join("client.mjs")))
    })();
    require_peer(
        "Node.js with the npm packages of tests/peers/foxglove",
        "install Node.js and npm (`apt-get install nodejs npm`) and run `npm ci` in \
         tests/peers/foxglove (`bash .ci/run` does this); SHARED_INTENT_NODE names another node",
        probe,
    )
}
