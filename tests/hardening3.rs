//! The third hostile catalogue (issue 33), its file-system half: nothing the user wrote is
//! deleted or made preselect's, no device, FIFO or hard link is replaced or written
//! through, no temporary is left, and every impossible output is refused before the work.
//! Each test failed before its fix; numbers refer to the issue's items.

mod common;
use common::{assert_refused, bin, generate_into, names, signal, small_obstacle, spawn_paused};

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

const MANIFEST: &str = ".preselect-manifest.json";

/// One generated folder and one trained network, made once for the suite; tests that
/// change a folder copy it first.
struct Fixture {
    _dir: tempfile::TempDir,
    gen_dir: PathBuf,
    net: PathBuf,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let gen_dir = dir.path().join("gen");
        let g = generate_into(&gen_dir);
        assert!(g.status.success(), "{}", String::from_utf8_lossy(&g.stderr));
        let nets = dir.path().join("nets");
        let t = bin()
            .args([
                "train", "-q", "--runs", "1", "--epochs", "3", "--hidden", "3",
            ])
            .arg("--data")
            .arg(gen_dir.join("dataset.csv"))
            .arg("--out")
            .arg(&nets)
            .output()
            .unwrap();
        assert!(t.status.success(), "{}", String::from_utf8_lossy(&t.stderr));
        Fixture {
            gen_dir,
            net: nets.join("net-br-1.json"),
            _dir: dir,
        }
    })
}

/// A copy of the fixture's generated folder at `to`, manifest and all.
fn copy_gen(to: &Path) -> PathBuf {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(&fixture().gen_dir).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
    to.to_path_buf()
}

fn view(run: &Path, out: Option<&Path>) -> Command {
    let mut c = bin();
    c.arg("view").arg(run);
    if let Some(o) = out {
        c.arg("--out").arg(o);
    }
    c
}

fn eval(out: &Path) -> Command {
    let mut c = bin();
    c.args(["eval", "--scenario", "obstacle", "--net"])
        .arg(&fixture().net)
        .arg("--out")
        .arg(out);
    c
}

/// `solve` with the fixture's network on two targets, to `out`.
fn solve(out: &Path) -> Command {
    let mut c = bin();
    c.args([
        "solve",
        "-q",
        "--scenario",
        "obstacle",
        "--targets",
        "-",
        "--net",
    ])
    .arg(&fixture().net)
    .arg("--out")
    .arg(out);
    c
}

fn solve_with_stdin(mut c: Command) -> Output {
    use std::io::Write;
    let mut child = c
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // A command refused before it reads stdin closes the pipe: no error of the test's.
    let _ = child
        .stdin
        .take()
        .unwrap()
        .write_all(b"x,y\n20,60\n-30,50\n");
    child.wait_with_output().unwrap()
}

fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "{:?}: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
}

fn mkfifo(path: &Path) {
    assert!(Command::new("mkfifo").arg(path).status().unwrap().success());
}

fn is_fifo(path: &Path) -> bool {
    use std::os::unix::fs::FileTypeExt;
    std::fs::symlink_metadata(path)
        .unwrap()
        .file_type()
        .is_fifo()
}

/// Reads a FIFO to its end on a thread (its writer waits for a reader); `take` gives what
/// it read, and fails where nothing came within 30 s (the FIFO was replaced, say).
struct Drain(std::sync::mpsc::Receiver<Vec<u8>>);

fn drain(path: &Path) -> Drain {
    let path = path.to_path_buf();
    let (send, receive) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = send.send(std::fs::read(path).unwrap());
    });
    Drain(receive)
}

impl Drain {
    fn take(self) -> Vec<u8> {
        self.0
            .recv_timeout(std::time::Duration::from_secs(30))
            .expect("nothing was written into the FIFO")
    }
}

/// 33.1: `view` and `eval --out` list only the files they wrote; the user's `notes.txt`
/// and `mydir/` stay theirs, so the next `generate` refuses the folder instead of deleting
/// them.
#[test]
fn view_and_eval_record_only_their_own_files() {
    let dir = tempfile::tempdir().unwrap();
    let run = copy_gen(&dir.path().join("run"));
    std::fs::write(run.join("notes.txt"), "mine").unwrap();
    std::fs::create_dir(run.join("mydir")).unwrap();
    std::fs::write(run.join("mydir/keep.txt"), "mine too").unwrap();
    ok(&view(&run, None).output().unwrap());
    ok(&eval(&run).output().unwrap());
    let manifest = std::fs::read_to_string(run.join(MANIFEST)).unwrap();
    assert!(
        manifest.contains("\"viewer.html\"") && manifest.contains("\"eval.csv\""),
        "{manifest}"
    );
    assert!(
        !manifest.contains("notes.txt") && !manifest.contains("mydir"),
        "{manifest}"
    );
    assert_refused(&generate_into(&run), &["did not write", "mydir, notes.txt"]);
    assert_eq!(
        std::fs::read_to_string(run.join("notes.txt")).unwrap(),
        "mine"
    );
    assert!(run.join("mydir/keep.txt").is_file());
}

/// 33.2: an output that is a FIFO or a link to one is written in place and stays what it
/// was (`solve --out`, `view --out`, `eval --out` whose `eval.csv` is one); a socket is
/// refused before the work. (A FIFO stands for `/dev/null`, which a test run as root must
/// not risk.)
#[test]
fn fifos_and_links_to_them_are_written_in_place() {
    let dir = tempfile::tempdir().unwrap();
    let pipe = dir.path().join("answers.pipe");
    mkfifo(&pipe);
    let link = dir.path().join("answers.csv");
    std::os::unix::fs::symlink(&pipe, &link).unwrap();
    for out in [&pipe, &link] {
        let reader = drain(&pipe);
        ok(&solve_with_stdin(solve(out)));
        assert!(is_fifo(&pipe), "replaced by a regular file");
        let text = String::from_utf8(reader.take()).unwrap();
        assert!(text.starts_with("x,y,status"), "{text}");
        assert_eq!(text.lines().count(), 3);
        assert!(is_fifo(&pipe));
    }
    assert!(std::fs::symlink_metadata(&link).unwrap().is_symlink());

    let reader = drain(&pipe);
    let v = view(&fixture().gen_dir, Some(&link)).output().unwrap();
    ok(&v);
    assert!(String::from_utf8(reader.take()).unwrap().contains("<html"));
    assert!(is_fifo(&pipe));
    // The page to stdout (a pipe here) is not followed by the "wrote" line there.
    let v = view(&fixture().gen_dir, Some(Path::new("/dev/stdout")))
        .output()
        .unwrap();
    ok(&v);
    let page = String::from_utf8(v.stdout).unwrap();
    assert!(page.contains("<html") && !page.contains("wrote /dev/stdout"));

    let evald = dir.path().join("evald");
    std::fs::create_dir(&evald).unwrap();
    mkfifo(&evald.join("eval.csv"));
    let reader = drain(&evald.join("eval.csv"));
    ok(&eval(&evald).output().unwrap());
    assert!(
        String::from_utf8(reader.take())
            .unwrap()
            .starts_with("target_x,")
    );
    assert!(is_fifo(&evald.join("eval.csv")));

    let sock = dir.path().join("sock");
    let _listener = std::os::unix::net::UnixListener::bind(&sock).unwrap();
    assert_refused(
        &solve_with_stdin(solve(&sock)),
        &["--out", "neither a regular file"],
    );
    assert_eq!(
        names(dir.path()),
        ["answers.csv", "answers.pipe", "evald", "sock"]
    );
}

/// 33.3: a lock file with a second name (a hard link to the user's file) or another
/// user's is refused with exit 2; the linked file keeps its bytes.
#[test]
fn a_hard_linked_or_foreign_lock_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let victim = dir.path().join("victim.txt");
    std::fs::write(&victim, "the victim's bytes").unwrap();
    let lock = dir.path().join(".out.preselect-lock");
    std::fs::hard_link(&victim, &lock).unwrap();
    let out = dir.path().join("out");
    assert_refused(
        &generate_into(&out),
        &[".out.preselect-lock", "2 hard links"],
    );
    assert_eq!(
        std::fs::read_to_string(&victim).unwrap(),
        "the victim's bytes"
    );
    assert!(!out.exists());

    // Another user's lock: made so by chown, which needs root (as CI and this project's
    // machines run).
    std::fs::remove_file(&lock).unwrap();
    std::fs::write(&lock, "").unwrap();
    let chown = Command::new("chown")
        .arg("12345")
        .arg(&lock)
        .status()
        .unwrap();
    assert!(chown.success(), "this test needs root to chown the lock");
    assert_refused(
        &generate_into(&out),
        &[".out.preselect-lock", "another user", "uid 12345"],
    );
    assert!(!out.exists());
}

/// 33.4: `solve --net` writes nowhere inside a folder preselect wrote: not over its
/// dataset, not over its networks, not in a folder below it.
#[test]
fn solve_never_writes_into_a_preselect_folder() {
    let dir = tempfile::tempdir().unwrap();
    let run = copy_gen(&dir.path().join("run"));
    std::fs::create_dir(run.join("sub")).unwrap();
    let before = std::fs::read(run.join("dataset.csv")).unwrap();
    for out in [
        "dataset.csv",
        "best-br.json",
        "answers.csv",
        "sub/answers.csv",
    ] {
        let s = solve_with_stdin(solve(&run.join(out)));
        assert_refused(&s, &["--out", "a folder preselect wrote", MANIFEST]);
    }
    assert_eq!(std::fs::read(run.join("dataset.csv")).unwrap(), before);
    assert!(!run.join("answers.csv").exists() && !run.join("sub/answers.csv").exists());
    // Beside the folder is fine.
    ok(&solve_with_stdin(solve(&dir.path().join("answers.csv"))));
}

/// 33.7, 33.15: a manifest over 1 MiB is refused unread; a broken one is named for what
/// is wrong with it, not reported missing.
#[test]
fn a_manifest_is_capped_and_its_faults_named() {
    let dir = tempfile::tempdir().unwrap();
    let out = copy_gen(&dir.path().join("out"));
    let cases: [(&str, &[&str]); 5] = [
        (
            r#"{"written_by": "preselect", "files": ["dataset.csv""#,
            &["not valid JSON", "EOF", "line 1"],
        ),
        ("", &["not valid JSON", "EOF"]),
        (
            r#"{"written_by": "preselect", "files": "dataset.csv"}"#,
            &["not a preselect manifest", "invalid type"],
        ),
        (
            r#"{"written_by": "preselect", "files": [], "files": []}"#,
            &["duplicate field `files`"],
        ),
        (
            r#"{"written_by": "someone", "files": []}"#,
            &["written by `someone`"],
        ),
    ];
    for (text, needles) in cases {
        std::fs::write(out.join(MANIFEST), text).unwrap();
        let g = generate_into(&out);
        let line = assert_refused(&g, needles);
        assert!(!line.contains("no preselect manifest"), "{line}");
    }
    // 600 MB of spaces would be read whole before; now the size alone refuses it.
    let f = std::fs::File::create(out.join(MANIFEST)).unwrap();
    f.set_len(600 << 20).unwrap();
    let g = generate_into(&out);
    assert_refused(&g, &["629145600 bytes", "1 MiB"]);
    assert!(out.join("dataset.csv").is_file(), "the folder is untouched");
}

/// Spawns `c` paused at `stage`, sends SIGINT there, and returns its code and stderr.
fn interrupt_at(mut c: Command, stage: &str) -> (Option<i32>, String) {
    signal(spawn_paused(&mut c, stage, "60"), "INT")
}

/// 33.8: an interrupt while `view`, `solve` or `eval` writes its file removes the
/// temporary and says that nothing was written; the run folder stays one `generate` may
/// replace.
#[test]
fn an_interrupted_write_leaves_no_temporary() {
    let dir = tempfile::tempdir().unwrap();
    let run = copy_gen(&dir.path().join("run"));
    let before = names(&run);
    let (code, rest) = interrupt_at(view(&run, None), "write");
    assert_eq!(code, Some(130), "{rest}");
    assert!(
        rest.contains("interrupted (SIGINT); nothing was written"),
        "{rest}"
    );
    assert_eq!(names(&run), before, "no .viewer.html.*.tmp left");
    ok(&generate_into(&run));

    let answers = dir.path().join("answers.csv");
    let targets = dir.path().join("targets.csv");
    std::fs::write(&targets, "x,y\n20,60\n").unwrap();
    let mut s = bin();
    s.args(["solve", "-q", "--scenario", "obstacle", "--net"])
        .arg(&fixture().net)
        .arg("--targets")
        .arg(&targets)
        .arg("--out")
        .arg(&answers);
    let (code, rest) = interrupt_at(s, "write");
    assert_eq!(code, Some(130), "{rest}");
    assert!(
        rest.contains("nothing was written") && !rest.contains("folder"),
        "{rest}"
    );

    let evald = dir.path().join("evald");
    std::fs::create_dir(&evald).unwrap();
    let (code, rest) = interrupt_at(eval(&evald), "write");
    assert_eq!(code, Some(130), "{rest}");
    assert!(rest.contains("nothing was written"), "{rest}");
    assert!(names(&evald).is_empty(), "{:?}", names(&evald));
    assert_eq!(
        names(dir.path()),
        [".run.preselect-lock", "evald", "run", "targets.csv"]
    );
}

/// A path of exactly `len` bytes under `root`, made of folders of at most 200 bytes.
fn path_of_length(root: &Path, len: usize) -> PathBuf {
    let mut p = root.to_path_buf();
    while p.as_os_str().len() + 201 < len {
        p = p.join("d".repeat(200));
    }
    let last = len - p.as_os_str().len() - 1;
    std::fs::create_dir_all(&p).unwrap();
    p.join("o".repeat(last))
}

/// 33.9: a long `--out` works where its files fit the file system (a 4 028-byte path did
/// on 2026-12-17), and one too long is refused before the work, saying so.
#[test]
fn a_long_out_works_or_is_refused_up_front() {
    let dir = tempfile::tempdir().unwrap();
    let fits = path_of_length(dir.path(), 4028);
    ok(&generate_into(&fits));
    assert!(fits.join("dataset.csv").is_file());
    let too_long = path_of_length(dir.path(), 4070);
    let started = std::time::Instant::now();
    let g = generate_into(&too_long);
    assert_refused(&g, &["too long for the file system"]);
    assert!(
        started.elapsed().as_secs() < 5,
        "refused only after the work"
    );
}

/// 33.10: a bind mount as `--out` is a mount point (same file system, same device as its
/// parent), refused before the work. Needs root for `mount --bind`, as CI has.
#[test]
fn a_bind_mount_is_refused_up_front() {
    let dir = tempfile::tempdir().unwrap();
    let (source, target) = (dir.path().join("source"), dir.path().join("target"));
    std::fs::create_dir(&source).unwrap();
    std::fs::create_dir(&target).unwrap();
    let mounted = Command::new("mount")
        .arg("--bind")
        .arg(&source)
        .arg(&target)
        .status()
        .unwrap();
    assert!(mounted.success(), "this test needs root for mount --bind");
    struct Unmount(PathBuf);
    impl Drop for Unmount {
        fn drop(&mut self) {
            let _ = Command::new("umount").arg(&self.0).status();
        }
    }
    let _unmount = Unmount(target.clone());
    let started = std::time::Instant::now();
    assert_refused(&generate_into(&target), &["mount point"]);
    assert!(
        started.elapsed().as_secs() < 5,
        "refused only after the work"
    );
    assert!(names(&source).is_empty());
}

/// 33.11: `view` whose default `viewer.html` cannot be written (a folder stands there)
/// exits 2 before building the page.
#[test]
fn view_checks_its_default_page_up_front() {
    let dir = tempfile::tempdir().unwrap();
    let run = copy_gen(&dir.path().join("run"));
    std::fs::create_dir(run.join("viewer.html")).unwrap();
    assert_refused(
        &view(&run, None).output().unwrap(),
        &["viewer.html", "a folder"],
    );
    assert!(run.join("viewer.html").is_dir());
}

/// `run`'s folder keeps its page and manifest: the new rules do not refuse preselect's own
/// writes into its staging folder (a run into a folder below another one's parent).
#[test]
fn a_run_into_a_fresh_folder_still_writes_its_page() {
    let dir = tempfile::tempdir().unwrap();
    let s = small_obstacle();
    let out = dir.path().join("run");
    let r = bin()
        .args([
            "run",
            "-q",
            "--backend",
            "cpu",
            "--epochs",
            "5",
            "--runs",
            "1",
            "--scenario",
        ])
        .arg(s)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    ok(&r);
    let manifest = std::fs::read_to_string(out.join(MANIFEST)).unwrap();
    for name in names(&out).iter().filter(|n| *n != MANIFEST) {
        assert!(
            manifest.contains(&format!("\"{name}\"")),
            "{name}: {manifest}"
        );
        assert!(
            name.len() <= MANIFEST.len(),
            "{name} is longer than the probe"
        );
    }
    assert!(out.join("viewer.html").is_file());
}
