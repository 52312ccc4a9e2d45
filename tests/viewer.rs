//! `viewer.html` in a real browser. `run` writes it and `view` writes the same page again; its
//! self-test (`viewer.html#selftest`, read back with `chromium --dump-dom`) must agree with
//! the Rust: the networks' angles and reached points at the path points (`eval.csv`), along
//! the dense path and over the area within 1e-9, and every violation flag exactly; a
//! screenshot must show the obstacle and the arm. Without a browser on PATH when the tests
//! are built, the browser tests are ignored (`build.rs`); with `PRESELECT_REQUIRE_BROWSER=1`
//! (CI) a missing browser fails them.

mod common;
use common::{assert_refused, bin};

use preselect::check::{Checker, Rule, dense_path};
use preselect::experiment::DENSE_STEP;
use preselect::nn::{Dataset, Mlp, json};
use preselect::scenario::Scenario;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

const TOLERANCE: f64 = 1e-9;
/// The screenshot's size, and the two colours it must hold (`COLOURS` in viewer-model.js).
const WINDOW: (u32, u32) = (1000, 700);
const OBSTACLE: [u8; 3] = [0x3c, 0x3c, 0x3c];
const ARM: [u8; 3] = [0x1e, 0x50, 0xc8];

/// One small run for every test: `obstacle` with pools of 300, so that smoothing leaves
/// short tiles and the small networks (2-4-7, 60 epochs) leave violations to compare.
struct Fixture {
    _dir: tempfile::TempDir,
    scenario: PathBuf,
    out: PathBuf,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let show = bin()
            .args(["scenario", "show", "obstacle"])
            .output()
            .unwrap();
        let text = String::from_utf8(show.stdout).unwrap();
        let scenario = dir.path().join("tiny.toml");
        std::fs::write(&scenario, text.replace("pool = 5000", "pool = 300")).unwrap();
        let out = dir.path().join("run");
        let run = bin()
            .args(["run", "--quiet", "--backend", "cpu", "--runs", "1"])
            .args(["--epochs", "60", "--hidden", "4", "--scenario"])
            .arg(&scenario)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        Fixture {
            _dir: dir,
            scenario,
            out,
        }
    })
}

#[test]
fn run_writes_one_self_contained_page() {
    let f = fixture();
    let page = std::fs::read_to_string(f.out.join("viewer.html")).unwrap();
    assert!(page.len() < 2_000_000, "{} bytes", page.len());
    for outside in ["<link", " src=", "href=\"http", "url(", "@import", "fetch("] {
        assert!(
            !page.contains(outside),
            "the page refers outside: {outside}"
        );
    }
    let data = embedded(&page);
    let nets: Vec<&str> = data["nets"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n["name"].as_str().unwrap())
        .collect();
    assert_eq!(nets, ["br", "lm"]);
    let rows = Dataset::read(&f.out.join("dataset.csv")).unwrap().rows();
    assert_eq!(data["rows"].as_array().unwrap().len(), rows);
    let pools = std::fs::read_to_string(f.out.join("pools.csv")).unwrap();
    assert_eq!(
        data["tiles"].as_array().unwrap().len(),
        pools.lines().count() - 1
    );
    let states: Vec<&str> = data["tiles"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["state"].as_str().unwrap())
        .collect();
    // The page shows each tile in the state pools.csv gives it.
    let header: Vec<&str> = pools.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "state").unwrap();
    let want: Vec<&str> = pools
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(col).unwrap())
        .collect();
    assert_eq!(states, want);
    assert!(states.contains(&"inactive"));
    assert!(states.contains(&"repaired") || states.contains(&"short"));
}

fn embedded(page: &str) -> Value {
    let start = r#"<script type="application/json" id="viewer-data">"#;
    let i = page.find(start).expect("the data element") + start.len();
    let len = page[i..].find("</script>").unwrap();
    serde_json::from_str(&page[i..i + len]).unwrap()
}

#[test]
fn view_writes_the_same_page_and_refuses_a_folder_that_is_not_a_run() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let again = dir.path().join("again.html");
    let v = bin()
        .arg("view")
        .arg(&f.out)
        .arg("--out")
        .arg(&again)
        .output()
        .unwrap();
    assert!(v.status.success(), "{}", String::from_utf8_lossy(&v.stderr));
    assert!(
        std::fs::read(&again).unwrap() == std::fs::read(f.out.join("viewer.html")).unwrap(),
        "run and view build the page through the same loader"
    );
    let missing = bin()
        .arg("view")
        .arg(dir.path().join("none"))
        .output()
        .unwrap();
    assert_refused(&missing, &["no such folder"]);
    std::fs::copy(f.out.join("summary.json"), dir.path().join("summary.json")).unwrap();
    std::fs::copy(f.out.join("dataset.csv"), dir.path().join("dataset.csv")).unwrap();
    let no_pools = bin().arg("view").arg(dir.path()).output().unwrap();
    assert_refused(&no_pools, &["pools.csv"]);
}

include!("support/find_browser.rs");

/// A Chromium-family browser, or None after a loud SKIP (a failure where one is required).
fn browser(test: &str) -> Option<PathBuf> {
    let found = find_browser();
    if found.is_none() {
        if std::env::var("PRESELECT_REQUIRE_BROWSER").is_ok_and(|v| v == "1") {
            panic!("PRESELECT_REQUIRE_BROWSER=1 but no chromium on PATH (or PRESELECT_BROWSER)");
        }
        // Straight to the file descriptor: the test harness would hide an eprintln!.
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr(),
            "SKIP {test}: no browser (chromium) on PATH; set PRESELECT_BROWSER to one"
        );
    }
    found
}

/// Runs headless Chromium on `url` with `args`; its stdout goes to a file (a dump of the DOM
/// is larger than a pipe holds), and a browser that hangs is killed after a minute.
fn chromium(exe: &Path, args: &[String], url: &str) -> String {
    let profile = tempfile::tempdir().unwrap();
    let stdout = tempfile::NamedTempFile::new().unwrap();
    let mut child = Command::new(exe)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg(format!("--window-size={},{}", WINDOW.0, WINDOW.1))
        .args(args)
        .arg(url)
        .stdout(Stdio::from(stdout.reopen().unwrap()))
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("{} did not finish in 60 s", exe.display());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    std::fs::read_to_string(stdout.path()).unwrap()
}

fn page_url(f: &Fixture, fragment: &str) -> String {
    let file = std::fs::canonicalize(f.out.join("viewer.html")).unwrap();
    format!("file://{}{fragment}", file.display())
}

/// The self-test's JSON, from the `<pre id="selftest-result">` of the dumped DOM.
fn selftest_result(dom: &str) -> Value {
    let open = dom
        .find(r#"<pre id="selftest-result""#)
        .expect("the self-test element in the dumped DOM");
    let body = open + dom[open..].find('>').unwrap() + 1;
    let len = dom[body..].find("</pre>").unwrap();
    let text = dom[body..body + len]
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&nbsp;", "\u{a0}")
        .replace("&amp;", "&");
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("self-test output: {e}: {text:.300}"))
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn strings(v: &Value) -> Vec<String> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_str().unwrap().to_string())
        .collect()
}

/// The largest difference seen, and the number of flag lists compared.
#[derive(Default)]
struct Tally {
    /// The arm's joint limits: the page, like `Mlp::pose`, holds the angles to them.
    limits: Vec<f64>,
    worst: f64,
    flags: usize,
    flagged: usize,
}

impl Tally {
    fn close(&mut self, what: &str, page: &[f64], rust: &[f64]) {
        assert_eq!(page.len(), rust.len(), "{what}");
        for (a, b) in page.iter().zip(rust) {
            let d = (a - b).abs();
            self.worst = self.worst.max(d);
            assert!(d <= TOLERANCE, "{what}: page {a} vs Rust {b}");
        }
    }

    fn flags(&mut self, what: &str, page: &Value, checker: &Checker, beta: &[f64]) {
        let rust: Vec<String> = checker.violations(beta).iter().map(Rule::key).collect();
        assert_eq!(strings(page), rust, "{what}: violations of {beta:?}");
        self.flags += 1;
        self.flagged += usize::from(!rust.is_empty());
    }

    /// A network's pose at a target, as the page computed it, against the Rust's.
    fn pose(&mut self, what: &str, s: &Value, net: &Mlp, checker: &Checker, links: &[f64]) {
        let target = numbers(&s["target"]);
        let beta = net.pose([target[0], target[1]], &self.limits);
        self.close(&format!("{what} angles"), &numbers(&s["beta"]), &beta);
        let reached = preselect::arm::end_point(links, &beta);
        self.close(
            &format!("{what} reached"),
            &numbers(&s["reached"]),
            &reached,
        );
        self.flags(what, &s["violations"], checker, &beta);
    }
}

/// eval.csv of `net` on the fixture's scenario: target, reached and angles per path point.
fn eval_csv(f: &Fixture, net: &Path, dir: &Path) -> Vec<BTreeMap<String, f64>> {
    let e = bin()
        .args(["eval", "--net"])
        .arg(net)
        .arg("--scenario")
        .arg(&f.scenario)
        .arg("--out")
        .arg(dir)
        .output()
        .unwrap();
    assert!(e.status.success(), "{}", String::from_utf8_lossy(&e.stderr));
    let mut r = csv::Reader::from_path(dir.join("eval.csv")).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            header
                .iter()
                .zip(rec.iter())
                .map(|(h, v)| (h.clone(), v.parse().unwrap()))
                .collect()
        })
        .collect()
}

/// The path points against eval.csv, value by value.
fn compare_path(t: &mut Tally, page: &Value, eval: &[BTreeMap<String, f64>], n: usize) {
    let path = page.as_array().unwrap();
    assert_eq!(path.len(), eval.len());
    for (i, (p, e)) in path.iter().zip(eval).enumerate() {
        let what = format!("path point {i}");
        t.close(
            &what,
            &numbers(&p["target"]),
            &[e["target_x"], e["target_y"]],
        );
        t.close(
            &what,
            &numbers(&p["reached"]),
            &[e["reached_x"], e["reached_y"]],
        );
        let beta: Vec<f64> = (1..=n).map(|k| e[&format!("beta_{k}")]).collect();
        t.close(&what, &numbers(&p["beta"]), &beta);
    }
}

/// `run`'s own dense check, as report.md states it: which network, poses with a violation.
fn report_dense(f: &Fixture) -> (String, usize) {
    let report = std::fs::read_to_string(f.out.join("report.md")).unwrap();
    let section = report.split("## Dense path check (").nth(1).unwrap();
    let method = section.split(' ').next().unwrap().to_lowercase();
    let line = section
        .lines()
        .find(|l| l.contains("poses checked"))
        .unwrap();
    let count = line.split("; ").nth(1).unwrap().split(' ').next().unwrap();
    (method, count.parse().unwrap())
}

#[test]
#[cfg_attr(no_browser, ignore = "no Chromium on PATH when the tests were built")]
fn the_pages_numbers_and_flags_are_the_rusts() {
    let Some(exe) = browser("the_pages_numbers_and_flags_are_the_rusts") else {
        return;
    };
    let f = fixture();
    let started = Instant::now();
    let dom = chromium(&exe, &["--dump-dom".into()], &page_url(f, "#selftest"));
    let browser_seconds = started.elapsed().as_secs_f64();
    let r = selftest_result(&dom);
    for c in r["checks"].as_array().unwrap() {
        assert!(c["ok"].as_bool().unwrap(), "page check failed: {c}");
    }
    assert_eq!(r["errors"].as_array().unwrap().len(), 0, "{}", r["errors"]);
    assert_eq!(r["status"], "pass");

    let s = Scenario::from_file(&f.scenario).unwrap();
    let (links, checker) = (&s.arm.links, Checker::new(&s));
    let mut t = Tally {
        limits: s.limits_rad(),
        ..Tally::default()
    };
    let dense = dense_path(&s.path, DENSE_STEP);
    let page_dense = r["dense"]["points"].as_array().unwrap();
    assert_eq!(page_dense.len(), dense.len());
    for (p, q) in page_dense.iter().zip(&dense) {
        t.close("dense point", &numbers(p), q);
    }
    let (chosen, chosen_flagged) = report_dense(f);
    let evals = tempfile::tempdir().unwrap();
    for pn in r["nets"].as_array().unwrap() {
        let name = pn["name"].as_str().unwrap();
        let file = f.out.join(format!("best-{name}.json"));
        let (net, _) = json::load(&file).unwrap();
        let eval = eval_csv(f, &file, &evals.path().join(name));
        compare_path(&mut t, &pn["path"], &eval, s.n_links());
        for (what, list) in [("path", &pn["path"]), ("dense", &pn["dense"])] {
            for (i, p) in list.as_array().unwrap().iter().enumerate() {
                t.pose(&format!("{name} {what} {i}"), p, &net, &checker, links);
            }
        }
        let flagged = |v: &Value| {
            v.as_array()
                .unwrap()
                .iter()
                .filter(|p| !p["violations"].as_array().unwrap().is_empty())
                .count()
        };
        if name == chosen {
            assert_eq!(flagged(&pn["dense"]), chosen_flagged, "run's dense check");
        }
        for (i, p) in pn["probe"].as_array().unwrap().iter().enumerate() {
            t.pose(&format!("{name} probe {i}"), p, &net, &checker, links);
        }
    }
    let mut kinds = std::collections::BTreeSet::new();
    for (i, p) in r["synthetic"].as_array().unwrap().iter().enumerate() {
        t.flags(
            &format!("synthetic {i}"),
            &p["violations"],
            &checker,
            &numbers(&p["beta"]),
        );
        for k in strings(&p["violations"]) {
            kinds.insert(k.split(':').next().unwrap().to_string());
        }
    }
    assert_eq!(
        kinds.into_iter().collect::<Vec<_>>(),
        ["approach", "joint_limit", "obstacle", "self_crossing"],
        "every rule is compared"
    );
    compare_rows(&mut t, f, &r["rows"], &checker);
    eprintln!(
        "viewer self-test: {} flag lists equal ({} with a violation), largest difference {:.1e}, \
         browser {browser_seconds:.1} s",
        t.flags, t.flagged, t.worst
    );
    assert!(t.flagged >= 50, "enough poses with violations to compare");
}

/// The page lists the dataset rows whose pose breaks a rule; the Rust must list the same.
fn compare_rows(t: &mut Tally, f: &Fixture, page: &Value, checker: &Checker) {
    let data = Dataset::read(&f.out.join("dataset.csv")).unwrap();
    let page = page.as_object().unwrap();
    for r in 0..data.rows() {
        let beta = data.target(r);
        let listed = page
            .get(&r.to_string())
            .cloned()
            .unwrap_or(Value::Array(vec![]));
        t.flags(&format!("dataset row {r}"), &listed, checker, beta);
    }
}

#[test]
#[cfg_attr(no_browser, ignore = "no Chromium on PATH when the tests were built")]
fn a_screenshot_shows_the_obstacle_and_the_arm() {
    let Some(exe) = browser("a_screenshot_shows_the_obstacle_and_the_arm") else {
        return;
    };
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("viewer.png");
    chromium(
        &exe,
        &[format!("--screenshot={}", png.display())],
        &page_url(f, ""),
    );
    let img = image::open(&png).expect("a PNG screenshot").to_rgb8();
    assert_eq!(img.dimensions(), WINDOW);
    let near = |p: &image::Rgb<u8>, c: [u8; 3]| (0..3).all(|i| p.0[i].abs_diff(c[i]) <= 2);
    let count = |c: [u8; 3]| img.pixels().filter(|p| near(p, c)).count();
    let (obstacle, arm) = (count(OBSTACLE), count(ARM));
    let colours: std::collections::HashSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    assert!(obstacle > 2000, "{obstacle} obstacle pixels");
    assert!(arm > 300, "{arm} arm pixels");
    assert!(colours.len() > 20, "{} colours: blank?", colours.len());
}
