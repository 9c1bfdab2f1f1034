//! Shared by the deployment tests: real processes, never mocks — the release binary
//! (`shaftslam serve`), `redis-server` and `nginx` — each in a temporary directory of its own
//! and on a free loopback port (never a fixed one, so that tests run side by side, on a machine
//! that runs other servers, and in CI without clashing).
//!
//! Everything here is blocking std code (plus libc for signals and uids), so that both plain
//! `#[test]`s and `#[tokio::test]`s can use it; HTTP requests are the tests' own business
//! (reqwest). Every process is started in a process group of its own and killed, with the
//! group, when its handle is dropped, so a failing test leaves nothing running behind it.
//! A temporary directory is removed on drop too, except while a test is panicking: then it is
//! kept for a look, and its path is in the panic's output.
//!
//! Linux only (signals, uids, `setpriv`).
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::fmt;
use std::fs::File;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{Ipv4Addr, SocketAddr, TcpListener, TcpStream};
use std::os::unix::fs::PermissionsExt;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

/// How long a server may take to log its address, and Redis or nginx to accept connections.
pub const START_TIMEOUT: Duration = Duration::from_secs(30);

/// How long `stop()`/`terminate()` wait for a process to exit after SIGTERM before they kill
/// it: above the server's default `server.shutdown_grace_s` (30 s).
pub const STOP_TIMEOUT: Duration = Duration::from_secs(40);

/// How many times a start is tried again on another port when the free port found was taken
/// in the meantime (between dropping our listener and the process binding it).
const PORT_RETRIES: usize = 5;

// ---------------------------------------------------------------------------------------------
// Small helpers
// ---------------------------------------------------------------------------------------------

/// A port on 127.0.0.1 that was free a moment ago: bound with port 0, read, and released.
/// Another process may take it before ours binds it; the starters below try again on a new
/// port when that happens.
pub fn free_port() -> u16 {
    let listener = TcpListener::bind((Ipv4Addr::LOCALHOST, 0)).expect("binding 127.0.0.1:0");
    listener.local_addr().unwrap().port()
}

/// Whether this process runs as root (the tests that start the server as another uid need it).
pub fn is_root() -> bool {
    // SAFETY: geteuid has no preconditions and cannot fail.
    unsafe { libc::geteuid() == 0 }
}

/// A fresh, empty directory under the system's temporary directory, mode 0755 whatever the
/// umask, so that processes running as another uid (the server as 10001, nginx's workers as
/// `nobody`) can traverse it. Removed on drop unless the thread is panicking.
pub fn temp_dir(what: &str) -> TempDir {
    static N: AtomicUsize = AtomicUsize::new(0);
    let path = std::env::temp_dir().join(format!(
        "shaftslam-deploy-{what}-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::SeqCst)
    ));
    let _ = std::fs::remove_dir_all(&path);
    std::fs::create_dir_all(&path).unwrap_or_else(|e| panic!("creating {}: {e}", path.display()));
    set_mode(&path, 0o755);
    TempDir { path }
}

/// A temporary directory (see [`temp_dir`]).
#[derive(Debug)]
pub struct TempDir {
    path: PathBuf,
}

impl TempDir {
    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn join(&self, p: impl AsRef<Path>) -> PathBuf {
        self.path.join(p)
    }
}

impl std::ops::Deref for TempDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.path
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("kept for inspection: {}", self.path.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.path);
        }
    }
}

/// Sets a file's or directory's permission bits.
pub fn set_mode(path: &Path, mode: u32) {
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(mode))
        .unwrap_or_else(|e| panic!("chmod {mode:o} {}: {e}", path.display()));
}

/// Changes a file's or directory's owner (needs root).
pub fn chown(path: &Path, uid: u32, gid: u32) {
    std::os::unix::fs::chown(path, Some(uid), Some(gid))
        .unwrap_or_else(|e| panic!("chown {uid}:{gid} {}: {e}", path.display()));
}

/// The first ancestor of `path` (or `path` itself) that a uid other than its owner cannot
/// traverse (no `o+x`), if any: a process started as another uid cannot reach `path` then.
pub fn untraversable_ancestor(path: &Path) -> Option<PathBuf> {
    let path = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    path.ancestors()
        .find(|p| std::fs::metadata(p).map(|m| m.permissions().mode() & 0o001 == 0).unwrap_or(true))
        .map(Path::to_path_buf)
}

/// Finds `name` on PATH, then in the given fallback locations.
pub fn find_program(name: &str, fallbacks: &[&str]) -> Option<PathBuf> {
    let on_path = std::env::var_os("PATH")
        .into_iter()
        .flat_map(|p| std::env::split_paths(&p).collect::<Vec<_>>())
        .map(|dir| dir.join(name));
    on_path.chain(fallbacks.iter().map(PathBuf::from)).find(|p| is_executable(p))
}

fn is_executable(p: &Path) -> bool {
    std::fs::metadata(p).map(|m| m.is_file() && m.permissions().mode() & 0o111 != 0).unwrap_or(false)
}

/// Whether something accepts TCP connections at `addr` now.
pub fn accepts(addr: SocketAddr) -> bool {
    TcpStream::connect_timeout(&addr, Duration::from_millis(200)).is_ok()
}

/// Sends `signal` to process `pid`; false if there is no such process (any more).
pub fn signal(pid: u32, signal: i32) -> bool {
    // SAFETY: kill has no memory-safety preconditions.
    unsafe { libc::kill(pid as libc::pid_t, signal) == 0 }
}

/// Sends `signal` to every process of process group `pgid`.
fn signal_group(pgid: u32, signal: i32) -> bool {
    // SAFETY: as above; a negative pid names a process group.
    unsafe { libc::kill(-(pgid as libc::pid_t), signal) == 0 }
}

/// Whether `child` has exited, without reaping it: until it is reaped its pid, and so its
/// process group id, cannot be reused, so that signalling the group afterwards is safe.
fn exited(child: &Child) -> bool {
    // SAFETY: zeroed siginfo_t is a valid out-parameter; WNOWAIT leaves the child waitable.
    unsafe {
        let mut info: libc::siginfo_t = std::mem::zeroed();
        let r = libc::waitid(
            libc::P_PID,
            child.id() as libc::id_t,
            &mut info,
            libc::WEXITED | libc::WNOHANG | libc::WNOWAIT,
        );
        // -1: ECHILD, already reaped.
        r != 0 || info.si_pid() != 0
    }
}

/// Waits at most `timeout` for `child` to exit (without reaping it); whether it did.
fn wait_timeout(child: &Child, timeout: Duration) -> bool {
    let start = Instant::now();
    loop {
        if exited(child) {
            return true;
        }
        if start.elapsed() >= timeout {
            return false;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// SIGKILL to the child's whole process group (every process here is started as the leader
/// of a group of its own: nginx's workers and Redis' rewrite children go with it, and a
/// worker would outlive a master killed alone, keeping the port), then reaps the child.
fn kill_child(child: &mut Child) -> ExitStatus {
    signal_group(child.id(), libc::SIGKILL);
    child.wait().expect("waiting for a child")
}

/// SIGTERM, up to `timeout` for the exit, then [`kill_child`] (which, the child having
/// exited, only clears what is left of its group).
fn terminate_child(child: &mut Child, timeout: Duration) -> ExitStatus {
    if !exited(child) {
        signal(child.id(), libc::SIGTERM);
        wait_timeout(child, timeout);
    }
    kill_child(child)
}

fn read_lossy(path: &Path) -> String {
    std::fs::read(path).map(|b| String::from_utf8_lossy(&b).into_owned()).unwrap_or_default()
}

/// Stdout and stderr of a process into one log file of its directory.
fn log_to(path: &Path) -> (Stdio, Stdio) {
    let file = File::create(path).unwrap_or_else(|e| panic!("creating {}: {e}", path.display()));
    (Stdio::from(file.try_clone().unwrap()), Stdio::from(file))
}

// ---------------------------------------------------------------------------------------------
// Redis
// ---------------------------------------------------------------------------------------------

/// Options of a [`Redis`].
#[derive(Debug, Clone, Default)]
pub struct RedisOptions {
    /// `--appendonly yes`: every write goes to the append-only file in the instance's
    /// directory, so that [`Redis::start_again`] finds the data again (the restart tests).
    pub appendonly: bool,
    /// More arguments, e.g. `["--maxmemory", "10mb", "--maxmemory-policy", "volatile-lru"]`.
    pub extra_args: Vec<String>,
}

/// A `redis-server` of its own: free loopback port, own directory, no RDB snapshots
/// (`--save ""`), AOF as asked, in the foreground. Killed on drop.
pub struct Redis {
    program: PathBuf,
    options: RedisOptions,
    dir: TempDir,
    port: u16,
    child: Option<Child>,
    starts: usize,
}

impl Redis {
    /// Redis without persistence.
    pub fn start() -> Redis {
        Redis::start_with(RedisOptions::default())
    }

    /// Redis with `--appendonly yes`.
    pub fn start_aof() -> Redis {
        Redis::start_with(RedisOptions { appendonly: true, ..RedisOptions::default() })
    }

    pub fn start_with(options: RedisOptions) -> Redis {
        let program = find_program("redis-server", &["/usr/bin/redis-server", "/usr/local/bin/redis-server"])
            .unwrap_or_else(|| {
                panic!(
                    "redis-server not found on PATH: the multi-process tests need it \
                     (.ci/run installs it with apt: apt-get install redis-server)"
                )
            });
        let mut redis = Redis { program, options, dir: temp_dir("redis"), port: 0, child: None, starts: 0 };
        for attempt in 1..=PORT_RETRIES {
            redis.port = free_port();
            match redis.spawn() {
                Ok(()) => return redis,
                Err(StartError::PortTaken) if attempt < PORT_RETRIES => continue,
                Err(e) => panic!("redis-server did not start: {e}\n{}", redis.log()),
            }
        }
        unreachable!()
    }

    /// Starts it again after [`Redis::stop`] (or [`Redis::kill9`]), on the same port and in the
    /// same directory (with `appendonly`, it loads its data again before it answers PING).
    pub fn start_again(&mut self) {
        assert!(self.child.is_none(), "start_again: Redis is still running; stop() it first");
        for attempt in 1..=PORT_RETRIES {
            match self.spawn() {
                Ok(()) => return,
                // Someone else took the port meanwhile: it may be let go again.
                Err(StartError::PortTaken) if attempt < PORT_RETRIES => {
                    std::thread::sleep(Duration::from_millis(200))
                }
                Err(e) => panic!("redis-server did not start again: {e}\n{}", self.log()),
            }
        }
        unreachable!()
    }

    fn spawn(&mut self) -> Result<(), StartError> {
        self.starts += 1;
        let log = self.dir.join(format!("redis-{}.log", self.starts));
        let (out, err) = log_to(&log);
        let mut cmd = Command::new(&self.program);
        cmd.args(["--port", &self.port.to_string(), "--bind", "127.0.0.1"])
            .arg("--dir")
            .arg(self.dir.path())
            .args(["--save", ""])
            .args(["--appendonly", if self.options.appendonly { "yes" } else { "no" }])
            .args(["--daemonize", "no", "--protected-mode", "yes"])
            .args(&self.options.extra_args)
            .current_dir(self.dir.path())
            .stdin(Stdio::null())
            .stdout(out)
            .stderr(err)
            .process_group(0);
        let mut child = cmd.spawn().map_err(|e| StartError::Other(format!("spawning redis-server: {e}")))?;
        let addr = self.addr();
        let start = Instant::now();
        loop {
            if exited(&child) {
                let status = kill_child(&mut child);
                let text = read_lossy(&log);
                return Err(if text.contains("Address already in use") {
                    StartError::PortTaken
                } else {
                    StartError::Other(format!("redis-server exited with {status}"))
                });
            }
            // +PONG from our process, not from one that took the port meanwhile.
            if ping(addr) && redis_pid(addr) == Some(child.id()) {
                self.child = Some(child);
                return Ok(());
            }
            if start.elapsed() > START_TIMEOUT {
                kill_child(&mut child);
                return Err(StartError::Other(format!("no +PONG at {addr} within {START_TIMEOUT:?}")));
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    pub fn port(&self) -> u16 {
        self.port
    }

    pub fn addr(&self) -> SocketAddr {
        SocketAddr::from((Ipv4Addr::LOCALHOST, self.port))
    }

    /// `redis://127.0.0.1:PORT/0`, for `SHAFTSLAM__REDIS__URL`.
    pub fn url(&self) -> String {
        format!("redis://127.0.0.1:{}/0", self.port)
    }

    /// Its directory (AOF, logs).
    pub fn dir(&self) -> &Path {
        self.dir.path()
    }

    /// Process id while running.
    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(Child::id)
    }

    pub fn is_running(&self) -> bool {
        self.child.as_ref().is_some_and(|c| !exited(c))
    }

    /// Whether it answers PING with +PONG now.
    pub fn ping(&self) -> bool {
        ping(self.addr())
    }

    /// Every log line it wrote, of every start.
    pub fn log(&self) -> String {
        (1..=self.starts)
            .map(|n| read_lossy(&self.dir.join(format!("redis-{n}.log"))))
            .collect::<Vec<_>>()
            .join("")
    }

    /// Graceful stop: SIGTERM (Redis flushes the AOF and exits), waits; SIGKILL if it hangs.
    pub fn stop(&mut self) -> Option<ExitStatus> {
        self.child.take().map(|mut c| terminate_child(&mut c, STOP_TIMEOUT))
    }

    /// SIGKILL: a crash, nothing flushed beyond what the AOF fsync policy already wrote.
    pub fn kill9(&mut self) -> Option<ExitStatus> {
        self.child.take().map(|mut c| kill_child(&mut c))
    }

    /// One command over a fresh connection, e.g. `redis.cmd(&["SET", "k", "v"])`; its reply.
    /// No client crate needed: RESP is short enough to speak here.
    pub fn cmd(&self, args: &[&str]) -> Resp {
        command(self.addr(), args).unwrap_or_else(|e| panic!("Redis at {}, {args:?}: {e}", self.addr()))
    }
}

/// One command to the Redis at `addr` over a fresh connection; its reply.
pub fn command(addr: SocketAddr, args: &[&str]) -> std::io::Result<Resp> {
    let stream = TcpStream::connect_timeout(&addr, Duration::from_secs(2))?;
    stream.set_read_timeout(Some(Duration::from_secs(10)))?;
    let mut request = format!("*{}\r\n", args.len()).into_bytes();
    for a in args {
        request.extend_from_slice(format!("${}\r\n", a.len()).as_bytes());
        request.extend_from_slice(a.as_bytes());
        request.extend_from_slice(b"\r\n");
    }
    (&stream).write_all(&request)?;
    read_resp(&mut BufReader::new(&stream))
}

/// The process id that the Redis at `addr` reports (INFO server).
fn redis_pid(addr: SocketAddr) -> Option<u32> {
    let info = command(addr, &["INFO", "server"]).ok()?;
    info.as_str()?.lines().find_map(|l| l.strip_prefix("process_id:")).and_then(|p| p.trim().parse().ok())
}

impl Drop for Redis {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            kill_child(&mut c);
        }
    }
}

/// Whether a Redis at `addr` answers an inline `PING` with `+PONG` (not `-LOADING`, which a
/// Redis still reading its AOF answers).
pub fn ping(addr: SocketAddr) -> bool {
    let Ok(mut stream) = TcpStream::connect_timeout(&addr, Duration::from_millis(200)) else {
        return false;
    };
    let _ = stream.set_read_timeout(Some(Duration::from_millis(500)));
    if stream.write_all(b"PING\r\n").is_err() {
        return false;
    }
    let mut buf = [0u8; 64];
    let mut got = Vec::new();
    while !got.ends_with(b"\r\n") {
        match stream.read(&mut buf) {
            Ok(0) | Err(_) => return false,
            Ok(n) => got.extend_from_slice(&buf[..n]),
        }
    }
    got.starts_with(b"+PONG")
}

/// A Redis reply.
#[derive(Debug, Clone, PartialEq)]
pub enum Resp {
    Simple(String),
    Error(String),
    Int(i64),
    Bulk(String),
    Nil,
    Array(Vec<Resp>),
}

impl Resp {
    /// The text of a simple or bulk string.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Resp::Simple(s) | Resp::Bulk(s) => Some(s),
            _ => None,
        }
    }

    pub fn as_int(&self) -> Option<i64> {
        match self {
            Resp::Int(n) => Some(*n),
            _ => None,
        }
    }
}

fn read_resp(r: &mut impl BufRead) -> std::io::Result<Resp> {
    let mut line = String::new();
    r.read_line(&mut line)?;
    let line = line.trim_end_matches("\r\n");
    let bad = || std::io::Error::new(std::io::ErrorKind::InvalidData, format!("bad reply line {line:?}"));
    let (kind, rest) = line.split_at_checked(1).ok_or_else(bad)?;
    Ok(match kind {
        "+" => Resp::Simple(rest.into()),
        "-" => Resp::Error(rest.into()),
        ":" => Resp::Int(rest.parse().map_err(|_| bad())?),
        "$" => {
            let len: i64 = rest.parse().map_err(|_| bad())?;
            if len < 0 {
                Resp::Nil
            } else {
                let mut buf = vec![0; len as usize + 2];
                r.read_exact(&mut buf)?;
                buf.truncate(len as usize);
                Resp::Bulk(String::from_utf8_lossy(&buf).into_owned())
            }
        }
        "*" => {
            let len: i64 = rest.parse().map_err(|_| bad())?;
            if len < 0 {
                Resp::Nil
            } else {
                Resp::Array((0..len).map(|_| read_resp(r)).collect::<std::io::Result<_>>()?)
            }
        }
        _ => return Err(bad()),
    })
}

#[derive(Debug)]
enum StartError {
    PortTaken,
    Other(String),
}

impl fmt::Display for StartError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StartError::PortTaken => write!(f, "its port was taken"),
            StartError::Other(s) => f.write_str(s),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The shaftslam server
// ---------------------------------------------------------------------------------------------

/// How to start a [`Server`]; [`Server::builder`].
#[derive(Debug, Clone)]
pub struct ServerBuilder {
    args: Vec<String>,
    env: BTreeMap<String, String>,
    default_env: bool,
    user: Option<(u32, u32)>,
    current_dir: Option<PathBuf>,
}

impl ServerBuilder {
    /// An environment variable for the server (wins over the defaults).
    pub fn env(mut self, key: impl Into<String>, value: impl Into<String>) -> Self {
        self.env.insert(key.into(), value.into());
        self
    }

    pub fn envs<K: Into<String>, V: Into<String>>(mut self, vars: impl IntoIterator<Item = (K, V)>) -> Self {
        self.env.extend(vars.into_iter().map(|(k, v)| (k.into(), v.into())));
        self
    }

    /// No default variables (bind, log format, data dir): the server sees PATH and the given
    /// variables only, and the built-in defaults of everything else — as in a container.
    pub fn without_default_env(mut self) -> Self {
        self.default_env = false;
        self
    }

    /// Runs the server as this uid and gid, through `setpriv --reuid U --regid G
    /// --clear-groups` (needs root). The server's own directory is chowned to them.
    pub fn user(mut self, uid: u32, gid: u32) -> Self {
        self.user = Some((uid, gid));
        self
    }

    /// The server's working directory (default: its own temporary directory).
    pub fn current_dir(mut self, dir: impl Into<PathBuf>) -> Self {
        self.current_dir = Some(dir.into());
        self
    }

    /// The arguments (default `["serve"]`).
    pub fn args<S: Into<String>>(mut self, args: impl IntoIterator<Item = S>) -> Self {
        self.args = args.into_iter().map(Into::into).collect();
        self
    }

    /// Starts it and waits until it logs its address; panics (with its output) if it does not.
    pub fn start(self) -> Server {
        self.try_start().unwrap_or_else(|e| panic!("{e}"))
    }

    /// Starts it and waits until it logs its address; the failure, if it exits first or is
    /// not serving within [`START_TIMEOUT`] (then it is killed).
    pub fn try_start(self) -> Result<Server, StartFailure> {
        let dir = temp_dir("server");
        let mut server =
            Server { builder: self, dir, child: None, output: Output::default(), addr: None, starts: 0 };
        server.spawn()?;
        Ok(server)
    }
}

/// A server that did not start.
#[derive(Debug)]
pub struct StartFailure {
    /// Its exit status, None if it was still running at the timeout (and was then killed).
    pub status: Option<ExitStatus>,
    pub stdout: Vec<String>,
    pub stderr: Vec<String>,
}

impl fmt::Display for StartFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.status {
            Some(s) => writeln!(f, "shaftslam serve exited before serving, with {s}")?,
            None => {
                writeln!(f, "shaftslam serve logged no \"shaftslam serving\" line within {START_TIMEOUT:?}")?
            }
        }
        writeln!(f, "--- stdout\n{}", self.stdout.join("\n"))?;
        write!(f, "--- stderr\n{}", self.stderr.join("\n"))
    }
}

/// Lines a process printed, collected by reader threads.
#[derive(Clone, Default)]
struct Output {
    inner: Arc<(Mutex<OutputLines>, Condvar)>,
}

#[derive(Default)]
struct OutputLines {
    stdout: Vec<String>,
    stderr: Vec<String>,
    /// Pipes closed so far, over every start (two a start: stdout and stderr).
    closed: usize,
}

impl Output {
    fn read(&self, pipe: impl Read + Send + 'static, stderr: bool) {
        let out = self.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(pipe).lines() {
                let Ok(line) = line else { break };
                let (lines, cv) = &*out.inner;
                let mut l = lines.lock().unwrap();
                if stderr { &mut l.stderr } else { &mut l.stdout }.push(line);
                cv.notify_all();
            }
            let (lines, cv) = &*out.inner;
            lines.lock().unwrap().closed += 1;
            cv.notify_all();
        });
    }

    /// Waits until `found` returns Some for a stdout line from index `from` on, or both pipes
    /// close, or the time is up.
    fn wait_for<T>(
        &self,
        from: usize,
        timeout: Duration,
        closed_at: usize,
        mut found: impl FnMut(&str) -> Option<T>,
    ) -> Option<T> {
        let (lines, cv) = &*self.inner;
        let deadline = Instant::now() + timeout;
        let mut l = lines.lock().unwrap();
        let mut seen = from;
        loop {
            while seen < l.stdout.len() {
                if let Some(t) = found(&l.stdout[seen]) {
                    return Some(t);
                }
                seen += 1;
            }
            let now = Instant::now();
            if now >= deadline || l.closed >= closed_at {
                return None;
            }
            l = cv.wait_timeout(l, deadline - now).unwrap().0;
        }
    }

    fn snapshot(&self) -> (Vec<String>, Vec<String>) {
        let l = self.inner.0.lock().unwrap();
        (l.stdout.clone(), l.stderr.clone())
    }
}

/// The address in the start-up line, JSON (`"addr"` beside a message containing
/// "shaftslam serving") or human (`... shaftslam serving ... addr=127.0.0.1:41235 ...`).
fn serving_addr(line: &str) -> Option<SocketAddr> {
    if !line.contains("shaftslam serving") {
        return None;
    }
    if let Ok(v) = serde_json::from_str::<serde_json::Value>(line) {
        let message = v.get("message").or_else(|| v.pointer("/fields/message"))?.as_str()?;
        let addr = v.get("addr").or_else(|| v.pointer("/fields/addr"))?.as_str()?;
        return message.contains("shaftslam serving").then(|| addr.parse().ok()).flatten();
    }
    line.split_whitespace().find_map(|w| w.strip_prefix("addr=")).and_then(|a| a.parse().ok())
}

/// The release binary, `shaftslam serve`, as its own process: env cleared but for PATH and
/// the variables given, by default on 127.0.0.1:0 (the port it logs is read back), JSON logs,
/// and its data directory inside its own temporary directory. Killed on drop.
pub struct Server {
    builder: ServerBuilder,
    dir: TempDir,
    child: Option<Child>,
    output: Output,
    addr: Option<SocketAddr>,
    starts: usize,
}

impl Server {
    /// Defaults: `serve`, bind 127.0.0.1:0, JSON logs, data in its own directory.
    pub fn builder() -> ServerBuilder {
        ServerBuilder {
            args: vec!["serve".into()],
            env: BTreeMap::new(),
            default_env: true,
            user: None,
            current_dir: None,
        }
    }

    /// A server with the defaults.
    pub fn start() -> Server {
        Server::builder().start()
    }

    /// A server with the defaults and these variables, e.g. `[("SHAFTSLAM__REDIS__URL", url)]`.
    pub fn start_with_env<K: Into<String>, V: Into<String>>(
        vars: impl IntoIterator<Item = (K, V)>,
    ) -> Server {
        Server::builder().envs(vars).start()
    }

    fn spawn(&mut self) -> Result<(), StartFailure> {
        let b = &self.builder;
        let mut binary = PathBuf::from(env!("CARGO_BIN_EXE_shaftslam"));
        let mut env = BTreeMap::new();
        if b.default_env {
            env.insert("SHAFTSLAM__SERVER__BIND".to_string(), "127.0.0.1:0".to_string());
            env.insert("SHAFTSLAM__LOG__FORMAT".to_string(), "json".to_string());
            env.insert("SHAFTSLAM__JOBS__DATA_DIR".to_string(), self.dir.join("data").display().to_string());
        }
        env.extend(b.env.clone());
        let mut cmd = match b.user {
            None => Command::new(&binary),
            Some((uid, gid)) => {
                assert!(is_root(), "Server::user({uid}, {gid}) needs root (setpriv)");
                chown(self.dir.path(), uid, gid);
                // A checkout under a directory closed to others (/root, say): the uid cannot
                // reach the binary there, so it runs a copy in the server's own directory.
                if untraversable_ancestor(&binary).is_some() {
                    let copy = self.dir.join("shaftslam");
                    std::fs::copy(&binary, &copy)
                        .unwrap_or_else(|e| panic!("copying {} for uid {uid}: {e}", binary.display()));
                    set_mode(&copy, 0o755);
                    binary = copy;
                }
                let setpriv = find_program("setpriv", &["/usr/bin/setpriv", "/bin/setpriv"])
                    .expect("setpriv (util-linux) not found: needed to start the server as another uid");
                let mut c = Command::new(setpriv);
                c.args(["--reuid", &uid.to_string(), "--regid", &gid.to_string(), "--clear-groups", "--"])
                    .arg(&binary);
                c
            }
        };
        cmd.args(&b.args)
            .env_clear()
            .envs(std::env::var_os("PATH").map(|p| ("PATH", p)))
            .envs(&env)
            .current_dir(b.current_dir.as_deref().unwrap_or(self.dir.path()))
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .process_group(0);
        let mut child = cmd.spawn().unwrap_or_else(|e| panic!("spawning {}: {e}", binary.display()));
        self.starts += 1;
        let from = self.output.snapshot().0.len();
        self.output.read(child.stdout.take().unwrap(), false);
        self.output.read(child.stderr.take().unwrap(), true);
        let addr = self.output.wait_for(from, START_TIMEOUT, 2 * self.starts, serving_addr);
        match addr {
            Some(addr) => {
                self.addr = Some(addr);
                self.child = Some(child);
                Ok(())
            }
            None => {
                // Closed pipes: it is exiting; otherwise it hangs and is killed.
                let status = wait_timeout(&child, Duration::from_secs(5)).then(|| kill_child(&mut child));
                if status.is_none() {
                    kill_child(&mut child);
                }
                // Let the reader threads drain what is left.
                self.output.wait_for(usize::MAX, Duration::from_secs(2), 2 * self.starts, |_| Some(()));
                let (stdout, stderr) = self.output.snapshot();
                Err(StartFailure { status, stdout, stderr })
            }
        }
    }

    /// Starts it again, after [`Server::terminate`] or [`Server::kill9`], with the same
    /// settings, directory and data (a new port, unless a fixed bind was given).
    pub fn start_again(&mut self) {
        assert!(self.child.is_none(), "start_again: the server is still running");
        self.spawn().unwrap_or_else(|e| panic!("{e}"));
    }

    /// Its address, as logged (of the latest start).
    pub fn addr(&self) -> SocketAddr {
        self.addr.expect("the server started")
    }

    /// `http://127.0.0.1:PORT`.
    pub fn base(&self) -> String {
        format!("http://{}", self.addr())
    }

    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base())
    }

    /// Its own temporary directory (default working and data directory: `dir()/data`).
    pub fn dir(&self) -> &Path {
        self.dir.path()
    }

    /// Process id (of the server itself: setpriv execs it) while running.
    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(Child::id)
    }

    pub fn is_running(&self) -> bool {
        self.child.as_ref().is_some_and(|c| !exited(c))
    }

    /// SIGKILL (a crash: no graceful shutdown) and its exit status.
    pub fn kill9(&mut self) -> ExitStatus {
        kill_child(&mut self.child.take().expect("the server is running"))
    }

    /// SIGTERM (graceful shutdown), waits for the exit ([`STOP_TIMEOUT`], then SIGKILL).
    pub fn terminate(&mut self) -> ExitStatus {
        let mut child = self.child.take().expect("the server is running");
        terminate_child(&mut child, STOP_TIMEOUT)
    }

    /// Waits at most `timeout` for it to exit by itself.
    pub fn wait_exit(&mut self, timeout: Duration) -> Option<ExitStatus> {
        if !wait_timeout(self.child.as_ref()?, timeout) {
            return None;
        }
        Some(kill_child(&mut self.child.take().unwrap()))
    }

    /// Every line it printed so far, stdout then stderr (`stderr: ` before each), of every
    /// start: for failure messages.
    pub fn output(&self) -> String {
        let (out, err) = self.output.snapshot();
        out.into_iter().chain(err.into_iter().map(|l| format!("stderr: {l}"))).collect::<Vec<_>>().join("\n")
    }

    pub fn stdout_lines(&self) -> Vec<String> {
        self.output.snapshot().0
    }

    pub fn stderr_lines(&self) -> Vec<String> {
        self.output.snapshot().1
    }

    /// Its stdout lines that are JSON objects (the log events with `log.format=json`).
    pub fn json_logs(&self) -> Vec<serde_json::Value> {
        self.stdout_lines().iter().filter_map(|l| serde_json::from_str(l).ok()).collect()
    }

    /// Waits at most `timeout` for a stdout line (printed at any time) for which `pred`
    /// holds, and returns it.
    pub fn wait_for_line(&self, timeout: Duration, mut pred: impl FnMut(&str) -> bool) -> Option<String> {
        self.output.wait_for(0, timeout, 2 * self.starts, |l| pred(l).then(|| l.to_string()))
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            kill_child(&mut c);
        }
        if std::thread::panicking() {
            eprintln!("--- output of the server\n{}", self.output());
        }
    }
}

// ---------------------------------------------------------------------------------------------
// nginx
// ---------------------------------------------------------------------------------------------

/// The proxy settings that deploy/nginx.conf uses too (included, not copied, so the tests
/// exercise what is shipped).
pub fn nginx_proxy_conf() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("deploy/nginx-proxy.conf")
}

/// nginx in front of some backends: an upstream of them (round robin, the shipped proxy
/// settings of deploy/nginx-proxy.conf), on a free loopback port, with its configuration, pid
/// file, logs and temporary paths all in its own directory (`-p`, `-c`, `-e`). Foreground
/// (`daemon off`) with a master and one worker. Killed on drop.
///
/// Run as root, the master switches its worker to the build's default user (`nobody`): no
/// `user root;` is needed, because the worker reads no file (the master opens the logs) and
/// nginx itself chowns the temporary paths it creates to that user; the worker only needs
/// to traverse the directory, which is why temporary directories here are mode 0755.
pub struct Nginx {
    program: PathBuf,
    dir: TempDir,
    backends: Vec<String>,
    port: u16,
    child: Option<Child>,
}

impl Nginx {
    /// nginx proxying to `backends` ("127.0.0.1:PORT" each, or anything nginx takes after
    /// `server`).
    pub fn start<B: ToString>(backends: &[B]) -> Nginx {
        assert!(!backends.is_empty(), "nginx needs at least one backend");
        let program = find_program("nginx", &["/usr/sbin/nginx"]).unwrap_or_else(|| {
            panic!(
                "nginx not found (on PATH or /usr/sbin/nginx): the multi-process tests need it \
                 (.ci/run installs it with apt: apt-get install nginx)"
            )
        });
        let mut nginx = Nginx {
            program,
            dir: temp_dir("nginx"),
            backends: backends.iter().map(ToString::to_string).collect(),
            port: 0,
            child: None,
        };
        for attempt in 1..=PORT_RETRIES {
            nginx.port = free_port();
            match nginx.spawn() {
                Ok(()) => return nginx,
                Err(StartError::PortTaken) if attempt < PORT_RETRIES => continue,
                Err(e) => panic!("nginx did not start: {e}\n{}", nginx.log()),
            }
        }
        unreachable!()
    }

    fn conf(&self) -> String {
        let d = self.dir.path().display();
        let servers: String = self
            .backends
            .iter()
            .map(|b| format!("        server {b} max_fails=1 fail_timeout=5s;\n"))
            .collect();
        format!(
            "# Written by tests/deploy_support: nginx for one test, everything in {d}.
daemon off;
master_process on;
worker_processes 1;
pid {d}/nginx.pid;
error_log {d}/error.log info;
events {{
    worker_connections 256;
}}
http {{
    access_log {d}/access.log;
    client_body_temp_path {d}/client_body;
    proxy_temp_path {d}/proxy;
    fastcgi_temp_path {d}/fastcgi;
    uwsgi_temp_path {d}/uwsgi;
    scgi_temp_path {d}/scgi;
    upstream shaftslam {{
{servers}        keepalive 16;
        keepalive_timeout 5s;
    }}
    server {{
        listen 127.0.0.1:{port};
        location / {{
            proxy_pass http://shaftslam;
            include {proxy};
        }}
    }}
}}
",
            port = self.port,
            proxy = nginx_proxy_conf().display(),
        )
    }

    fn spawn(&mut self) -> Result<(), StartError> {
        let conf = self.dir.join("nginx.conf");
        std::fs::write(&conf, self.conf()).unwrap();
        let _ = std::fs::remove_file(self.dir.join("error.log"));
        let _ = std::fs::remove_file(self.dir.join("nginx.pid"));
        let (out, err) = log_to(&self.dir.join("stderr.log"));
        let mut child = Command::new(&self.program)
            .arg("-p")
            .arg(self.dir.path())
            .arg("-c")
            .arg(&conf)
            // Without -e nginx opens its compiled-in error log (/var/log/nginx/error.log)
            // before it reads the configuration.
            .arg("-e")
            .arg(self.dir.join("error.log"))
            .current_dir(self.dir.path())
            .stdin(Stdio::null())
            .stdout(out)
            .stderr(err)
            .process_group(0)
            .spawn()
            .map_err(|e| StartError::Other(format!("spawning nginx: {e}")))?;
        let addr = self.addr();
        let start = Instant::now();
        loop {
            if exited(&child) {
                let status = kill_child(&mut child);
                return Err(if self.log().contains("Address already in use") {
                    StartError::PortTaken
                } else {
                    StartError::Other(format!("nginx exited with {status}"))
                });
            }
            // nginx writes its pid file once it has bound its port: so it is ours that
            // accepts, not a process that took the port meanwhile (nginx then tries to bind
            // for 2.5 s before it gives up).
            let pid = std::fs::read_to_string(self.dir.join("nginx.pid")).ok();
            if pid.is_some_and(|p| p.trim() == child.id().to_string()) && accepts(addr) {
                self.child = Some(child);
                return Ok(());
            }
            if start.elapsed() > START_TIMEOUT {
                kill_child(&mut child);
                return Err(StartError::Other(format!("nothing accepts at {addr} within {START_TIMEOUT:?}")));
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    pub fn port(&self) -> u16 {
        self.port
    }

    pub fn addr(&self) -> SocketAddr {
        SocketAddr::from((Ipv4Addr::LOCALHOST, self.port))
    }

    /// `http://127.0.0.1:PORT`.
    pub fn base(&self) -> String {
        format!("http://{}", self.addr())
    }

    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base())
    }

    pub fn dir(&self) -> &Path {
        self.dir.path()
    }

    /// The master's process id while running.
    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(Child::id)
    }

    /// Its configuration file.
    pub fn conf_path(&self) -> PathBuf {
        self.dir.join("nginx.conf")
    }

    /// Its error log and stderr (for failure messages).
    pub fn log(&self) -> String {
        format!(
            "--- nginx error.log\n{}--- nginx stderr\n{}",
            read_lossy(&self.dir.join("error.log")),
            read_lossy(&self.dir.join("stderr.log"))
        )
    }

    pub fn access_log(&self) -> String {
        read_lossy(&self.dir.join("access.log"))
    }

    /// Fast shutdown (SIGTERM: the master stops its workers and exits), waited for.
    pub fn stop(&mut self) -> Option<ExitStatus> {
        self.child.take().map(|mut c| terminate_child(&mut c, STOP_TIMEOUT))
    }
}

impl Drop for Nginx {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            // SIGKILL to the group: the master and its workers (a worker outlives a master
            // killed alone, and keeps the port).
            kill_child(&mut c);
        }
        if std::thread::panicking() {
            eprintln!("{}", self.log());
        }
    }
}
