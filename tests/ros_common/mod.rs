//! What the ROS test binaries (`tests/ros.rs`, `tests/sim.rs`) share: processes stopped by
//! their PIDs, free loopback ports, Debian's roscore, and reading what they wrote.
#![allow(dead_code)]

use std::io::Read;
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use serde_json::Value;

/// One ROS test at a time.
pub static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

pub fn swarmcam() -> Command {
    Command::new(env!("CARGO_BIN_EXE_swarmcam"))
}

pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("swarmcam-ros-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

pub fn free_port() -> u16 {
    let l = TcpListener::bind("127.0.0.1:0").expect("bind a free port");
    l.local_addr().expect("local address").port()
}

/// A child process stopped and reaped when dropped, so that a failing test stops everything
/// it started: SIGINT first (roscore then stops its master and rosout), SIGKILL after 10 s.
pub struct Proc {
    child: Option<Child>,
    name: &'static str,
}

impl Proc {
    pub fn start(name: &'static str, cmd: &mut Command) -> Proc {
        let child = cmd
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {name}: {e} (run scripts/ensure-ros)"));
        Proc {
            child: Some(child),
            name,
        }
    }

    pub fn pid(&self) -> u32 {
        self.child.as_ref().expect("running").id()
    }

    pub fn signal(&self, sig: &str) {
        let ok = Command::new("kill")
            .args([sig, &self.pid().to_string()])
            .status()
            .expect("kill")
            .success();
        assert!(ok, "kill {sig} {} ({})", self.pid(), self.name);
    }

    pub fn alive(&mut self) -> bool {
        matches!(self.child.as_mut().map(|c| c.try_wait()), Some(Ok(None)))
    }

    /// Waits for it to exit by itself, at most `limit`.
    pub fn wait(&mut self, limit: Duration) -> std::process::ExitStatus {
        let start = Instant::now();
        loop {
            if let Some(status) = self
                .child
                .as_mut()
                .expect("running")
                .try_wait()
                .expect("wait")
            {
                self.child = None;
                return status;
            }
            assert!(
                start.elapsed() < limit,
                "{} did not exit within {limit:?}",
                self.name
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    pub fn stop(mut self) {
        self.end();
    }

    fn end(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = Command::new("kill")
                .args(["-INT", &c.id().to_string()])
                .status();
            let start = Instant::now();
            while start.elapsed() < Duration::from_secs(10) {
                if let Ok(Some(_)) = c.try_wait() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(50));
            }
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        self.end();
    }
}

/// The environment of every ROS process of a test: its master, loopback, its own ROS_HOME.
pub fn ros_env(cmd: &mut Command, port: u16, home: &Path) {
    cmd.env("ROS_MASTER_URI", format!("http://127.0.0.1:{port}"))
        .env("ROS_IP", "127.0.0.1")
        .env_remove("ROS_HOSTNAME")
        .env("ROS_HOME", home)
        .env("ROS_LOG_DIR", home.join("log"));
}

/// Starts Debian's roscore (the master and rosout) on `port` and waits until the master
/// accepts connections.
pub fn start_master(port: u16, home: &Path) -> Proc {
    let mut cmd = Command::new("roscore");
    cmd.args(["-p", &port.to_string()])
        .stdout(Stdio::null())
        .stderr(Stdio::null());
    ros_env(&mut cmd, port, home);
    let master = Proc::start("roscore", &mut cmd);
    let start = Instant::now();
    while TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "roscore did not start on {port}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    master
}

pub fn read_to_string(p: &Path) -> String {
    let mut s = String::new();
    if let Ok(mut f) = std::fs::File::open(p) {
        let _ = f.read_to_string(&mut s);
    }
    s
}

pub fn f(v: &Value) -> f64 {
    v.as_f64().expect("a number")
}

/// The Python with `mcap` and `mcap-ros1-support` (`scripts/ensure-python` installs it).
pub fn mcap_python() -> PathBuf {
    let python = std::env::var_os("SWARMCAM_MCAP_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("target/py-venv/bin/python"));
    assert!(
        python.exists(),
        "{}: no Python with mcap; run scripts/test (it installs one) or set SWARMCAM_MCAP_PYTHON",
        python.display()
    );
    python
}
