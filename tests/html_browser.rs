//! `ctbt check --format html` in a real headless browser (Chromium): the
//! page renders, the verdict is in the rendered text, the pictures have a
//! size, and the checks-table filter (the page's script) hides and shows
//! rows when a verdict box is unticked and ticked again.
//!
//! The browser is found on PATH (`chromium-headless-shell`, `chromium`,
//! …) or named by `CTBT_BROWSER`. Without one the test fails, saying how to
//! install it; `CTBT_NO_BROWSER=1` skips it, loudly.

mod common;
use common::*;

use std::path::{Path, PathBuf};
use std::time::Duration;

const INSTALL: &str = "install one with `apt-get install chromium-headless-shell` (Debian/Ubuntu; \
`.ci/run` does this), or name a Chromium binary in CTBT_BROWSER; \
set CTBT_NO_BROWSER=1 to skip this test";

/// A Chromium-family browser, or None when the run asked to skip.
fn browser() -> Option<PathBuf> {
    if std::env::var("CTBT_NO_BROWSER").as_deref() == Ok("1") {
        // Straight to the process's stderr: the harness captures
        // `eprintln!` of passing tests, and this must be seen.
        use std::io::Write;
        let _ = std::io::stderr().write_all(
            b"\n*** SKIPPED: the headless-browser test of the HTML report (CTBT_NO_BROWSER=1) ***\n\n",
        );
        return None;
    }
    if let Some(named) = std::env::var_os("CTBT_BROWSER") {
        let path = PathBuf::from(named);
        assert!(
            path.is_file(),
            "CTBT_BROWSER={} is not a file; {INSTALL}",
            path.display()
        );
        return Some(path);
    }
    let names = [
        "chromium-headless-shell",
        "chrome-headless-shell",
        "chromium",
        "chromium-browser",
        "google-chrome",
    ];
    let path = std::env::var_os("PATH").unwrap_or_default();
    let found = std::env::split_paths(&path)
        .flat_map(|dir| names.iter().map(move |n| dir.join(n)))
        .find(|p| p.is_file());
    Some(found.unwrap_or_else(|| {
        panic!("no headless browser found on PATH (looked for {names:?}); {INSTALL}")
    }))
}

/// Appended to a copy of the page: exercises the filter the way a user
/// would (a click on each verdict box, then again) and writes what the
/// rendering shows into `<pre id="browser-test">` as JSON.
const PROBE: &str = r#"<script>
(function () {
  function visible(rows) {
    return Array.prototype.filter.call(rows, function (r) { return r.getClientRects().length > 0; }).length;
  }
  var out = [];
  document.querySelectorAll('section.spec').forEach(function (s) {
    var rows = s.querySelectorAll('tr.check');
    var entry = { verdict: s.querySelector('p.verdict').innerText, rows: rows.length,
                  visible: visible(rows), unticked: {}, figures: {} };
    s.querySelectorAll('input[data-filter]').forEach(function (b) {
      b.click();
      entry.unticked[b.getAttribute('data-filter')] = visible(rows);
      b.click();
    });
    entry.visible_again = visible(rows);
    s.querySelectorAll('figure').forEach(function (f) {
      var svg = f.querySelector('svg');
      var r = svg ? svg.getBoundingClientRect() : { width: 0, height: 0 };
      entry.figures[f.className] = [r.width, r.height];
    });
    out.push(entry);
  });
  var pre = document.createElement('pre');
  pre.id = 'browser-test';
  pre.textContent = JSON.stringify({ sections: out, text: document.body.innerText });
  document.body.appendChild(pre);
})();
</script>
"#;

/// The DOM after the page's scripts ran, as Chromium dumps it.
fn rendered_dom(browser: &Path, page: &Path, profile: &Path) -> String {
    let out = assert_cmd::Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--disable-extensions",
            "--dump-dom",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("file://{}", page.display()))
        .timeout(Duration::from_secs(60))
        .output()
        .expect("the browser runs");
    assert!(
        out.status.success(),
        "{} failed ({:?}): {}",
        browser.display(),
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("a UTF-8 DOM")
}

/// The probe's JSON from the dumped DOM.
fn probe_result(dom: &str) -> serde_json::Value {
    let start = dom
        .find("<pre id=\"browser-test\">")
        .unwrap_or_else(|| panic!("the probe did not run; DOM:\n{dom}"))
        + "<pre id=\"browser-test\">".len();
    let end = start + dom[start..].find("</pre>").expect("</pre>");
    let text = dom[start..end]
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&nbsp;", "\u{a0}")
        .replace("&amp;", "&");
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("probe JSON: {e}: {text}"))
}

/// `data-verdict` of each `tr.check` in each section of the page as ctbt
/// wrote it, and each section's verdict.
fn written(html: &str) -> Vec<(String, Vec<String>)> {
    let attr = |s: &str| s.split('"').next().unwrap().to_string();
    html.split("<section class=\"spec\"")
        .skip(1)
        .map(|section| {
            let verdict = attr(section.split("data-verdict=\"").nth(1).unwrap());
            let rows = section
                .split("<tr class=\"check\" data-verdict=\"")
                .skip(1)
                .map(attr)
                .collect();
            (verdict, rows)
        })
        .collect()
}

#[test]
fn the_html_report_renders_in_a_headless_browser_and_its_filter_works() {
    let Some(browser) = browser() else { return };
    let dir = tempfile::tempdir().unwrap();
    let page = dir.path().join("report.html");
    // Two specs on one page: a one-state design and one with a portrait.
    ctbt()
        .args(["check", "--format", "html", "-o"])
        .arg(&page)
        .arg(spec("thermostat.json"))
        .arg(spec("pendulum-published.json"))
        .timeout(Duration::from_secs(120))
        .assert()
        .code(1);
    let html = std::fs::read_to_string(&page).unwrap();
    let expected = written(&html);
    assert_eq!(expected.len(), 2, "two sections");
    let probed = dir.path().join("probed.html");
    std::fs::write(&probed, html.replace("</body>", &format!("{PROBE}</body>"))).unwrap();
    let result = probe_result(&rendered_dom(
        &browser,
        &probed,
        &dir.path().join("profile"),
    ));

    let text = result["text"].as_str().unwrap();
    let sections = result["sections"].as_array().unwrap();
    assert_eq!(sections.len(), 2);
    for ((verdict, rows), seen) in expected.iter().zip(sections) {
        // The verdict as rendered (innerText: laid out, not just present).
        assert_eq!(seen["verdict"], format!("verdict: {verdict}"), "{seen}");
        assert!(text.contains(&format!("verdict: {verdict}")), "{text}");
        assert_eq!(seen["rows"], rows.len(), "{seen}");
        assert_eq!(
            seen["visible"],
            rows.len(),
            "every row shown at first: {seen}"
        );
        let unticked = seen["unticked"].as_object().unwrap();
        let mut classes: Vec<&String> = rows.iter().collect();
        classes.sort();
        classes.dedup();
        assert_eq!(unticked.len(), classes.len(), "a box per verdict: {seen}");
        for v in classes {
            let others = rows.iter().filter(|r| *r != v).count();
            assert_eq!(
                unticked[v.as_str()],
                others,
                "unticking {v} hides exactly its rows: {seen}"
            );
        }
        assert_eq!(seen["visible_again"], rows.len(), "ticked again: {seen}");
    }
    // The pendulum's pictures are laid out with a size.
    let figures = &sections[1]["figures"];
    for class in ["prepares", "portrait"] {
        let size = figures[class]
            .as_array()
            .unwrap_or_else(|| panic!("no {class}: {figures}"));
        assert!(
            size.iter().all(|d| d.as_f64().unwrap() > 50.0),
            "{class} is not drawn: {figures}"
        );
    }
}
