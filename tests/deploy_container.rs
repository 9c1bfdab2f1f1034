//! The container image's runtime contract, tested where no container engine runs: the final
//! stage of the Dockerfile is read (USER, WORKDIR, ENV, VOLUME, ENTRYPOINT, CMD — so these
//! tests follow the Dockerfile when it changes) and the release binary is started exactly as
//! that stage would start it: as its uid and gid (setpriv), with only its environment (and
//! PATH), in a root-owned working directory it cannot write to, of which only the volume's
//! directory belongs to that uid. These tests need root, to start a process as another uid;
//! without it they say they are skipped and pass (CI runs as root).
//!
//! Also a smoke test of the multi-process harness (tests/deploy_support): Redis, and nginx
//! with the shipped proxy settings in front of one server.
#![cfg(target_os = "linux")]

mod deploy_support;

use std::net::SocketAddr;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use deploy_support::*;
use serde_json::{json, Value};

// ---------------------------------------------------------------------------------------------
// The Dockerfile's final stage
// ---------------------------------------------------------------------------------------------

/// What the final stage of the Dockerfile says about how the service runs.
#[derive(Debug, Default)]
struct FinalStage {
    /// USER uid:gid (numeric: the image has no name for the tests to look up).
    user: Option<(u32, u32)>,
    workdir: Option<PathBuf>,
    env: Vec<(String, String)>,
    volumes: Vec<PathBuf>,
    entrypoint: Vec<String>,
    cmd: Vec<String>,
}

/// The Dockerfile's instructions, continuation lines joined, comments dropped.
fn instructions(text: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut current = String::new();
    for line in text.lines() {
        let trimmed = line.trim();
        if current.is_empty() && (trimmed.is_empty() || trimmed.starts_with('#')) {
            continue;
        }
        // Comment lines inside a continued instruction are dropped by Docker too.
        if !current.is_empty() && trimmed.starts_with('#') {
            continue;
        }
        match trimmed.strip_suffix('\\') {
            Some(part) => {
                current.push_str(part);
                current.push(' ');
            }
            None => {
                current.push_str(trimmed);
                let (word, rest) = current.split_once(char::is_whitespace).unwrap_or((&current, ""));
                out.push((word.to_ascii_uppercase(), rest.trim().to_string()));
                current.clear();
            }
        }
    }
    out
}

/// A JSON array (exec form) or, failing that, words (shell form split on whitespace).
fn words(args: &str) -> Vec<String> {
    serde_json::from_str::<Vec<String>>(args)
        .unwrap_or_else(|_| args.split_whitespace().map(|w| w.trim_matches('"').to_string()).collect())
}

/// `ENV K=V K2="V 2"` or the old `ENV K V`.
fn env_pairs(args: &str) -> Vec<(String, String)> {
    let first = args.split_whitespace().next().unwrap_or("");
    if !first.contains('=') {
        let (k, v) = args.split_once(char::is_whitespace).expect("ENV K V");
        return vec![(k.to_string(), v.trim().to_string())];
    }
    let mut pairs = Vec::new();
    let mut rest = args.trim();
    while !rest.is_empty() {
        let (k, after) = rest.split_once('=').expect("ENV K=V");
        let (v, next) = match after.strip_prefix('"') {
            Some(quoted) => {
                let end = quoted.find('"').expect("closing quote in ENV");
                (&quoted[..end], &quoted[end + 1..])
            }
            None => after.split_once(char::is_whitespace).unwrap_or((after, "")),
        };
        pairs.push((k.trim().to_string(), v.to_string()));
        rest = next.trim();
    }
    pairs
}

impl FinalStage {
    fn read() -> FinalStage {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("Dockerfile");
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let all = instructions(&text);
        let last_from = all.iter().rposition(|(w, _)| w == "FROM").expect("a FROM in the Dockerfile");
        let mut stage = FinalStage::default();
        for (word, args) in &all[last_from + 1..] {
            match word.as_str() {
                "USER" => {
                    let (u, g) = args.split_once(':').unwrap_or((args, args));
                    let uid = u.parse().unwrap_or_else(|_| panic!("USER {args}: a numeric uid, please"));
                    let gid = g.parse().unwrap_or_else(|_| panic!("USER {args}: a numeric gid, please"));
                    stage.user = Some((uid, gid));
                }
                "WORKDIR" => {
                    let dir = PathBuf::from(args);
                    stage.workdir = Some(match &stage.workdir {
                        Some(prev) if dir.is_relative() => prev.join(dir),
                        _ => dir,
                    });
                }
                "ENV" => stage.env.extend(env_pairs(args)),
                "VOLUME" => stage.volumes.extend(words(args).into_iter().map(PathBuf::from)),
                "ENTRYPOINT" => stage.entrypoint = words(args),
                "CMD" => stage.cmd = words(args),
                _ => {}
            }
        }
        stage
    }

    /// Its working directory (Docker's default is /).
    fn workdir(&self) -> PathBuf {
        self.workdir.clone().unwrap_or_else(|| PathBuf::from("/"))
    }

    /// The arguments after the program: ENTRYPOINT's, then CMD's.
    fn args(&self) -> Vec<String> {
        let (program, args) = self.entrypoint.split_first().expect("an ENTRYPOINT in the final stage");
        assert!(
            Path::new(program).file_name().is_some_and(|n| n == "shaftslam"),
            "the ENTRYPOINT runs {program}, not the shaftslam binary"
        );
        args.iter().chain(&self.cmd).cloned().collect()
    }

    /// Its environment, for a test: the bind address replaced by 127.0.0.1:0 — never a fixed
    /// port in a test (tests run side by side, and the machine may run anything on 8080).
    fn test_env(&self) -> Vec<(String, String)> {
        let mut env = self.env.clone();
        let bind = env
            .iter_mut()
            .find(|(k, _)| k == "SHAFTSLAM__SERVER__BIND")
            .expect("ENV SHAFTSLAM__SERVER__BIND");
        let addr: SocketAddr = bind.1.parse().unwrap_or_else(|_| panic!("bind {:?} is an address", bind.1));
        assert!(
            addr.ip().is_unspecified(),
            "in a container the service must listen on all interfaces: {addr}"
        );
        bind.1 = "127.0.0.1:0".into();
        env
    }
}

#[test]
fn the_dockerfile_parser_reads_the_final_stage() {
    let text = "FROM a AS b\nUSER 1:1\nENV X=1\nFROM c\n# c\nRUN a \\\n  # inner\n  b\nUSER 10001:10002\n\
                WORKDIR /var\nWORKDIR lib\nENV A=1 B=\"two words\"\nENV C three\nVOLUME [\"/v1\", \"/v2\"]\n\
                ENTRYPOINT [\"/bin/shaftslam\", \"serve\"]\nCMD [\"--bind\", \"x\"]\n";
    let all = instructions(text);
    assert_eq!(all[4].0, "RUN");
    assert_eq!(all[4].1.split_whitespace().collect::<Vec<_>>(), ["a", "b"]);
    let last_from = all.iter().rposition(|(w, _)| w == "FROM").unwrap();
    assert_eq!(last_from, 3);
    assert_eq!(
        env_pairs("A=1 B=\"two words\""),
        vec![("A".to_string(), "1".to_string()), ("B".to_string(), "two words".to_string())]
    );
    assert_eq!(env_pairs("C three"), vec![("C".to_string(), "three".to_string())]);
    assert_eq!(words("[\"/v1\", \"/v2\"]"), ["/v1", "/v2"]);
    assert_eq!(words("/v1 /v2"), ["/v1", "/v2"]);
    // The real one.
    let stage = FinalStage::read();
    assert!(stage.user.is_some_and(|(u, _)| u != 0), "the image runs as a non-root uid: {stage:?}");
    assert!(!stage.volumes.is_empty(), "the image declares its data directory a volume: {stage:?}");
    assert_eq!(stage.args()[0], "serve");
}

// ---------------------------------------------------------------------------------------------
// The image's filesystem, mirrored in a temporary directory
// ---------------------------------------------------------------------------------------------

/// A directory standing for the image's root: WORKDIR (and every directory above it) exists,
/// root-owned, mode 0755 — not writable by the service's uid; with `volume`, the VOLUME's
/// directory below it too, owned by the service's uid and gid, as the Dockerfile creates it
/// (and as a named volume mounted there keeps it).
struct ImageRoot {
    root: TempDir,
    workdir: PathBuf,
    volume: PathBuf,
}

fn image_root(stage: &FinalStage, volume: bool) -> ImageRoot {
    let (uid, gid) = stage.user.expect("a USER in the final stage");
    let workdir_in_image = stage.workdir();
    assert!(workdir_in_image.is_absolute(), "WORKDIR {workdir_in_image:?}");
    // The volume that holds the job store: the one below WORKDIR (so that the default,
    // relative jobs.data_dir "data" lands in it).
    let volume_in_image = stage
        .volumes
        .iter()
        .find(|v| v.starts_with(&workdir_in_image))
        .unwrap_or_else(|| panic!("no VOLUME below WORKDIR {workdir_in_image:?}: {:?}", stage.volumes));
    let root = temp_dir("image-root");
    if let Some(p) = untraversable_ancestor(root.path()) {
        panic!("uid {uid} cannot traverse {} (set TMPDIR to a directory it can reach)", p.display());
    }
    let workdir = root.join(workdir_in_image.strip_prefix("/").unwrap());
    std::fs::create_dir_all(&workdir).unwrap();
    for dir in workdir.ancestors().take_while(|d| d.starts_with(root.path())) {
        set_mode(dir, 0o755);
        chown(dir, 0, 0);
    }
    let volume_dir = root.join(volume_in_image.strip_prefix("/").unwrap());
    if volume {
        std::fs::create_dir_all(&volume_dir).unwrap();
        set_mode(&volume_dir, 0o755);
        chown(&volume_dir, uid, gid);
    }
    ImageRoot { root, workdir, volume: volume_dir }
}

/// The server, started as the final stage starts it, in `image`.
fn builder_as_in_the_image(stage: &FinalStage, image: &ImageRoot) -> ServerBuilder {
    let (uid, gid) = stage.user.unwrap();
    Server::builder()
        .without_default_env()
        .envs(stage.test_env())
        .args(stage.args())
        .user(uid, gid)
        .current_dir(&image.workdir)
}

fn skipped_unless_root(test: &str) -> bool {
    if is_root() {
        return false;
    }
    eprintln!("{test}: skipped: needs root (to start the server as the image's uid with setpriv)");
    true
}

fn client() -> reqwest::Client {
    reqwest::Client::builder().timeout(Duration::from_secs(30)).build().unwrap()
}

fn datum_case() -> Value {
    json!({"dimensionless": {"r": 61.663, "k_bar": 4.812, "p": 0.5, "v_bar": 0.3187, "xi0": 0.5, "y_dot0": 3.41}})
}

fn async_sweep() -> Value {
    json!({"base": {"dimensionless": {"r": 61.663, "k_bar": 4.812, "v_bar": 0.3187, "y_dot0": 3.41}},
           "p_values": [0, 0.5], "async": true})
}

/// The files below `dir`, with their owners and sizes.
fn files_below(dir: &Path) -> Vec<(PathBuf, u32, u64)> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let meta = entry.metadata().unwrap();
        if meta.is_dir() {
            out.extend(files_below(&entry.path()));
        } else {
            out.push((entry.path(), meta.uid(), meta.len()));
        }
    }
    out
}

#[tokio::test]
async fn the_image_serves_computes_and_keeps_jobs_in_its_volume() {
    if skipped_unless_root("the_image_serves_computes_and_keeps_jobs_in_its_volume") {
        return;
    }
    let stage = FinalStage::read();
    let (uid, _) = stage.user.unwrap();
    let image = image_root(&stage, true);
    let mut server = builder_as_in_the_image(&stage, &image).start();
    let c = client();

    let res = c.get(server.url("/healthz")).send().await.unwrap();
    assert_eq!(res.status(), 200, "{}", server.output());
    let health: Value = res.json().await.unwrap();
    assert_eq!(health["status"], "ok");

    let res = c.post(server.url("/v1/simulations")).json(&datum_case()).send().await.unwrap();
    assert_eq!(res.status(), 200, "{}", server.output());
    let result: Value = res.json().await.unwrap();
    assert!(result["id"].is_string(), "{result}");

    let res = c.post(server.url("/v1/studies/impact-sweep")).json(&async_sweep()).send().await.unwrap();
    assert_eq!(res.status(), 202, "{}", server.output());
    let location = res.headers()["location"].to_str().unwrap().to_string();
    assert!(location.starts_with("/v1/jobs/"), "{location}");
    let start = Instant::now();
    let job = loop {
        let job: Value = c.get(server.url(&location)).send().await.unwrap().json().await.unwrap();
        match job["state"].as_str() {
            Some("succeeded") => break job,
            Some("queued" | "running") => {}
            _ => panic!("job {location}: {job}\n{}", server.output()),
        }
        assert!(start.elapsed() < Duration::from_secs(30), "job {location} not done in 30 s: {job}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    let result_url = job["result_url"].as_str().map_or(format!("{location}/result"), str::to_string);
    let res = c.get(server.url(&result_url)).send().await.unwrap();
    assert_eq!(res.status(), 200, "{job}");

    // Its store is in the volume, written by the service's uid; nothing else was created in
    // the working directory (it could not be: it is root's).
    let files = files_below(&image.volume);
    assert!(
        files.iter().any(|(_, owner, len)| *owner == uid && *len > 0),
        "no job store file of uid {uid} in the volume directory {}: {files:?}",
        image.volume.display()
    );
    let in_workdir: Vec<_> = std::fs::read_dir(&image.workdir).unwrap().map(|e| e.unwrap().path()).collect();
    assert_eq!(in_workdir, std::slice::from_ref(&image.volume), "only the volume in the working directory");

    // STOPSIGNAL SIGTERM: a graceful stop, exit status 0.
    let status = server.terminate();
    assert!(status.success(), "exit after SIGTERM: {status}\n{}", server.output());
    drop(image.root);
}

#[test]
fn without_the_volume_the_image_cannot_create_its_data_directory_and_says_so() {
    if skipped_unless_root("without_the_volume_the_image_cannot_create_its_data_directory_and_says_so") {
        return;
    }
    // The original bug: WORKDIR / (or any directory the uid cannot write) and no data
    // directory prepared for it.
    let stage = FinalStage::read();
    let image = image_root(&stage, false);
    let failure = match builder_as_in_the_image(&stage, &image).try_start() {
        Ok(server) => panic!("started without a writable data directory:\n{}", server.output()),
        Err(f) => f,
    };
    let status = failure.status.expect("it exits by itself");
    assert!(!status.success(), "{failure}");
    let stderr = failure.stderr.join("\n");
    let data_dir = image.volume.strip_prefix(&image.workdir).unwrap().display().to_string();
    assert!(
        stderr.contains(&data_dir) && stderr.contains("Permission denied"),
        "stderr names the data directory {data_dir:?} and the cause: {failure}"
    );
    assert!(!image.volume.exists());
}

// ---------------------------------------------------------------------------------------------
// The harness itself
// ---------------------------------------------------------------------------------------------

#[tokio::test]
async fn harness_redis_restarts_with_its_aof_and_nginx_proxies_past_a_dead_backend() {
    // Redis: AOF survives a restart on the same port and directory.
    let mut redis = Redis::start_aof();
    assert!(redis.ping());
    assert!(redis.url().starts_with("redis://127.0.0.1:") && redis.url().ends_with("/0"), "{}", redis.url());
    assert_eq!(redis.cmd(&["SET", "deploy:k", "v"]), Resp::Simple("OK".into()));
    let port = redis.port();
    assert!(redis.stop().is_some());
    assert!(!redis.ping());
    redis.start_again();
    assert_eq!(redis.port(), port);
    assert_eq!(redis.cmd(&["GET", "deploy:k"]).as_str(), Some("v"), "{}", redis.log());
    drop(redis);

    // nginx: one embedded server and one backend that refuses connections; every request is
    // answered by the live one (proxy_next_upstream error, POST included: non_idempotent).
    let server = Server::start();
    let dead = format!("127.0.0.1:{}", free_port());
    let mut nginx = Nginx::start(&[server.addr().to_string(), dead]);
    let c = client();
    for _ in 0..4 {
        let res = c.get(nginx.url("/healthz")).send().await.unwrap();
        assert_eq!(res.status(), 200, "{}", nginx.log());
        let res = c.post(nginx.url("/v1/simulations")).json(&datum_case()).send().await.unwrap();
        assert_eq!(res.status(), 200, "{}", nginx.log());
    }
    // A worker writes a request's access-log line after it has sent the answer, so the
    // client may read the answer first: the log is complete once the workers have exited.
    assert!(nginx.stop().is_some());
    assert!(!accepts(nginx.addr()));
    assert!(nginx.access_log().lines().count() >= 8, "{}", nginx.access_log());
}
