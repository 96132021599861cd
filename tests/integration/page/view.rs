//! The live view's page in a real browser: headless Chromium (Debian's
//! `chromium` and `chromium-driver`, which `make deps` installs) driven over
//! WebDriver, against the service replaying generated scenes.
//!
//! Set `FIBREGRASP_SCREENSHOT=docs/live-view.png` to save what the browser
//! shows (the README's picture).
//!
//! The status cells' tooltips are the objects' reasons, and a clicked
//! fibre is highlighted with the evidence of its status.
//!
//! The page is then checked as a bench PC's screen shows it, 1400 px wide:
//! the table fits without scrolling sideways, the measured and the
//! configured frame rate are shown, and a pause freezes the picture and the
//! table (a row can be clicked meanwhile) until resumed.

use std::time::Duration;

use base64::Engine as _;
use fibregrasp::contract::AnalysisResult;
use fibregrasp::overlay::{self, Evidence, OverlayStyle};
use image::RgbImage;
use serde_json::Value;

use crate::browser::Browser;
use crate::helpers::Scenes;

/// What the page shows at one moment: the picture's frame and pixels and the
/// table's frame and rows, read in one go.
struct Shown {
    seq: u64,
    highlight: Option<u32>,
    picture: RgbImage,
    table_seq: u64,
    rows: Vec<Value>,
}

const READ_PAGE: &str = r##"
const img = document.getElementById("view");
const c = document.createElement("canvas");
c.width = img.naturalWidth; c.height = img.naturalHeight;
c.getContext("2d").drawImage(img, 0, 0);
const rows = [...document.querySelectorAll("#objects tbody tr")].map((tr) => ({
  id: Number(tr.dataset.id), status: tr.dataset.status,
  selected: tr.classList.contains("selected"),
  why: tr.querySelector("td.c-status").title, rule: tr.querySelector("td.c-status").dataset.rule,
  cells: Object.fromEntries([...tr.cells].map((td) => [td.className.replace(/^c-/, ""), td.textContent])) }));
return { seq: Number(img.dataset.seq), highlight: img.dataset.highlight,
         current: img.currentSrc, named: img.dataset.url || "",
         png: c.toDataURL("image/png"),
         table_seq: Number(document.querySelector("#objects tbody").dataset.seq), rows };
"##;

async fn read_page(b: &Browser) -> Shown {
    // The element shows a new picture a moment before the page names its
    // frame (its load event comes after): read again until the picture
    // shown is the one named.
    let mut v = b.js(READ_PAGE).await;
    for _ in 0..100 {
        if v["current"] == v["named"] {
            break;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
        v = b.js(READ_PAGE).await;
    }
    assert_eq!(
        v["current"], v["named"],
        "the picture shown is never the one named"
    );
    let png = v["png"]
        .as_str()
        .unwrap()
        .trim_start_matches("data:image/png;base64,");
    let png = base64::engine::general_purpose::STANDARD
        .decode(png)
        .unwrap();
    Shown {
        seq: v["seq"].as_u64().unwrap(),
        highlight: v["highlight"].as_str().and_then(|s| s.parse().ok()),
        picture: image::load_from_memory(&png).unwrap().to_rgb8(),
        table_seq: v["table_seq"].as_u64().unwrap_or(u64::MAX),
        rows: v["rows"].as_array().unwrap().clone(),
    }
}

/// The overlay the page should show of `scene` at the page's default size
/// (with the highlighted object's evidence).
fn expected(scenes: &Scenes, scene: usize, highlight: Option<u32>) -> RgbImage {
    expected_with(scenes, scene, highlight, Evidence::Highlighted)
}

/// The same, with the evidence as asked.
fn expected_with(
    scenes: &Scenes,
    scene: usize,
    highlight: Option<u32>,
    evidence: Evidence,
) -> RgbImage {
    let style = OverlayStyle {
        scale: 0.5,
        highlight,
        evidence,
        ..OverlayStyle::default()
    };
    overlay::draw(&scenes.images[scene], &scenes.analysis(scene), &style)
}

/// Whether highlighting object `id` of `scene` draws evidence of its reason.
fn has_evidence(scenes: &Scenes, scene: usize, id: u32) -> bool {
    expected(scenes, scene, Some(id)) != expected_with(scenes, scene, Some(id), Evidence::Off)
}

/// Each row's status tooltip must be its object's reason's sentence.
fn assert_tooltips_are(rows: &[Value], result: &AnalysisResult) {
    assert_eq!(rows.len(), result.objects.len());
    for (row, o) in rows.iter().zip(&result.objects) {
        let why = o.reason.as_ref().expect("every object has a reason");
        assert_eq!(row["why"], why.message.as_str(), "object {}", o.id);
        assert_eq!(row["rule"], why.rule.as_str(), "object {}", o.id);
    }
}

/// The table's rows must be the analysis' objects: id, status, length.
fn assert_table_is(rows: &[Value], result: &AnalysisResult) {
    let got: Vec<(u64, String, String)> = rows
        .iter()
        .map(|r| {
            (
                r["id"].as_u64().unwrap(),
                r["status"].as_str().unwrap().to_string(),
                r["cells"]["length"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    let want: Vec<(u64, String, String)> = result
        .objects
        .iter()
        .map(|o| {
            (
                u64::from(o.id),
                o.status.as_str().to_string(),
                o.length_um.map_or("–".to_string(), |l| format!("{l:.0}")),
            )
        })
        .collect();
    assert_eq!(got, want);
}

#[tokio::test]
async fn the_page_shows_the_live_overlay_the_objects_and_highlights_a_clicked_fibre() {
    let dir = tempfile::tempdir().unwrap();
    let scenes = Scenes::write(dir.path(), 2, 960, 800);
    let (a, b) = (scenes.analysis(0), scenes.analysis(1));
    assert!(
        !a.objects.is_empty() && !b.objects.is_empty(),
        "the scenes must hold objects for the table to list"
    );
    assert_ne!(expected(&scenes, 0, None), expected(&scenes, 1, None));
    let svc = scenes.service(2.0, false);
    let browser = Browser::start().await;
    browser
        .client()
        .goto(&format!("http://{}/", svc.web()))
        .await
        .unwrap();

    // The picture loads, and is the overlay of the frame it names.
    browser
        .until(
            "the first picture",
            "return Number(document.getElementById('view').dataset.loads || 0) >= 1",
        )
        .await;
    let first = read_page(&browser).await;
    assert_eq!(
        first.picture,
        expected(&scenes, (first.seq % 2) as usize, None)
    );

    // It changes as frames arrive; the table follows it and lists the objects
    // the analysis finds in that scene.
    browser
        .until(
            "a newer frame",
            &format!(
                "return Number(document.getElementById('view').dataset.seq) > {}",
                first.seq
            ),
        )
        .await;
    let shown = loop {
        let s = read_page(&browser).await;
        if s.table_seq == s.seq {
            break s;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    assert!(shown.seq > first.seq);
    let scene = (shown.seq % 2) as usize;
    assert_eq!(shown.picture, expected(&scenes, scene, None));
    assert_ne!(
        shown.picture,
        first.picture.clone(),
        "the picture did not change"
    );
    assert_table_is(&shown.rows, &scenes.analysis(scene));
    // Hovering over a status tells why: its title is the reason's sentence.
    assert_tooltips_are(&shown.rows, &scenes.analysis(scene));

    // The counters are filled in.
    browser
        .until(
            "the frame rate",
            "return Number(document.getElementById('c-fps-an').textContent) > 0",
        )
        .await;
    let source = browser
        .js("return document.getElementById('c-source').textContent")
        .await;
    assert_eq!(source, "replay: running");

    // A click on a row highlights that fibre in the picture, with the
    // evidence of its status. Ids are per frame; both scenes have the one
    // chosen, and in both it has evidence to draw, so every later picture
    // shows it.
    let both = b.objects.len().min(a.objects.len()) as u32;
    let target = (0..both)
        .find(|&id| has_evidence(&scenes, 0, id) && has_evidence(&scenes, 1, id))
        .expect("an object with evidence in both scenes");
    // Found and clicked in one script: the table is redrawn with every
    // frame, so a row found by one WebDriver call may be gone by the next.
    browser
        .until(
            "the row to click",
            &format!(
                "const r = document.querySelector(\"#objects tbody tr[data-id='{target}']\"); \
                 if (r) {{ r.click(); return true; }} return false;"
            ),
        )
        .await;
    browser
        .until(
            "the highlighted picture",
            &format!("return document.getElementById('view').dataset.highlight === '{target}'"),
        )
        .await;
    let lit = read_page(&browser).await;
    assert_eq!(lit.highlight, Some(target));
    let scene = (lit.seq % 2) as usize;
    assert_ne!(
        lit.picture,
        expected(&scenes, scene, None),
        "the highlighted picture looks like the plain one"
    );
    assert_eq!(lit.picture, expected(&scenes, scene, Some(target)));
    assert_ne!(
        lit.picture,
        expected_with(&scenes, scene, Some(target), Evidence::Off),
        "the highlighted picture shows no evidence"
    );
    let selected: Vec<u64> = lit
        .rows
        .iter()
        .filter(|r| r["selected"] == true)
        .map(|r| r["id"].as_u64().unwrap())
        .collect();
    assert_eq!(selected, vec![u64::from(target)]);

    if let Ok(path) = std::env::var("FIBREGRASP_SCREENSHOT") {
        // Let a status event and the outline settle before the picture is taken.
        tokio::time::sleep(Duration::from_millis(1200)).await;
        let png = browser.client().screenshot().await.unwrap();
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).unwrap();
        }
        std::fs::write(&path, png).unwrap();
    }

    a_bench_screen_shows_it_all_and_pause_freezes_it(&browser, &scenes, target).await;
    browser.close().await;
}

/// How the table and the page fit the window, once the table has rows.
const FITS: &str = r##"
const wrap = document.getElementById("objects-wrap"), page = document.documentElement;
const rows = document.querySelectorAll("#objects tbody tr");
if (rows.length === 0) return false;
const grasp = [...rows].filter((r) => r.querySelector(".c-grasp").textContent !== "–").length;
return { inner: window.innerWidth, wrap: [wrap.scrollWidth, wrap.clientWidth],
         page: [page.scrollWidth, page.clientWidth], rows: rows.length, grasp };
"##;

/// The page at 1400x900: the table fits, the frame rates are shown, and
/// pausing freezes the picture and the table while frames come; a row
/// clicked meanwhile is highlighted once resumed. `target` is the object
/// highlighted so far.
async fn a_bench_screen_shows_it_all_and_pause_freezes_it(
    browser: &Browser,
    scenes: &Scenes,
    target: u32,
) {
    browser.client().set_window_size(1400, 900).await.unwrap();
    browser
        .until(
            "the window at 1400 px",
            "return window.innerWidth <= 1400 && window.innerWidth > 1200",
        )
        .await;
    let fits = browser.until("a table with rows", FITS).await;
    let n = |v: &Value| v.as_u64().unwrap();
    assert!(n(&fits["grasp"]) > 0, "no grasp points listed: {fits}");
    assert!(
        n(&fits["wrap"][0]) <= n(&fits["wrap"][1]),
        "the table scrolls: {fits}"
    );
    assert!(
        n(&fits["page"][0]) <= n(&fits["page"][1]),
        "the page scrolls: {fits}"
    );
    // The stage's column is folded away, and unfolds on request.
    let stage_shown = "return getComputedStyle(document.querySelector('#objects tbody td.c-stage')).display !== 'none'";
    assert_eq!(browser.js(stage_shown).await, false);
    browser
        .js("document.getElementById('stage-toggle').click(); return true")
        .await;
    assert_eq!(browser.js(stage_shown).await, true);
    browser
        .js("document.getElementById('stage-toggle').click(); return true")
        .await;

    // The measured rate beside the configured one (the replay's 2 fps).
    let fps = browser
        .until(
            "the measured frame rate",
            "const t = document.getElementById('c-fps').textContent; \
             return /^[0-9]+\\.[0-9] \\/ 2$/.test(t) ? t : false",
        )
        .await;
    let measured: f64 = fps
        .as_str()
        .unwrap()
        .split(" / ")
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(measured > 0.5 && measured < 4.0, "{fps}");

    // Paused by its key: the picture and the table stay while frames come.
    browser
        .client()
        .active_element()
        .await
        .unwrap()
        .send_keys("p")
        .await
        .unwrap();
    browser
        .until(
            "the pause",
            "return document.body.dataset.paused === 'true'",
        )
        .await;
    // (A picture already on its way when the key was pressed is shown with
    // its table; nothing after it.)
    let frozen = loop {
        let s = read_page(browser).await;
        if s.table_seq == s.seq {
            break s;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    let latest = n(&browser
        .js("return Number(document.body.dataset.latestSeq)")
        .await);
    browser
        .until(
            "two more frames announced",
            &format!(
                "return Number(document.body.dataset.latestSeq) >= {}",
                latest + 2
            ),
        )
        .await;
    // Another fibre is clicked meanwhile (one both scenes have).
    let (a, b) = (scenes.analysis(0), scenes.analysis(1));
    let other = (0..a.objects.len().min(b.objects.len()) as u32)
        .find(|&id| id != target)
        .expect("two objects in both scenes");
    browser
        .js(&format!(
            "document.querySelector(\"#objects tbody tr[data-id='{other}']\").click(); return true"
        ))
        .await;
    let still = read_page(browser).await;
    assert_eq!((still.seq, still.table_seq), (frozen.seq, frozen.table_seq));
    assert!(
        still.picture == frozen.picture,
        "the picture changed while paused"
    );
    let selected: Vec<u64> = still
        .rows
        .iter()
        .filter(|r| r["selected"] == true)
        .map(|r| r["id"].as_u64().unwrap())
        .collect();
    assert_eq!(selected, vec![u64::from(other)]);
    let mark = browser
        .js("const m = document.getElementById('paused'); return m.hidden ? '' : m.textContent")
        .await;
    let mark = mark.as_str().unwrap();
    assert!(
        mark.starts_with(&format!("paused at frame {}", frozen.seq)),
        "{mark}"
    );
    assert!(mark.contains("latest"), "{mark}");

    // Resumed by its button: it catches up, and shows the fibre clicked.
    browser
        .js("document.getElementById('pause').click(); return true")
        .await;
    browser
        .until(
            "the highlight of the fibre clicked while paused",
            &format!(
                "const v = document.getElementById('view'); \
                 return Number(v.dataset.seq) > {} && v.dataset.highlight === '{other}'",
                latest + 1
            ),
        )
        .await;
    let shown = loop {
        let s = read_page(browser).await;
        if s.table_seq == s.seq {
            break s;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    assert!(shown.seq > latest + 1);
    assert_eq!(
        shown.picture,
        expected(scenes, (shown.seq % 2) as usize, Some(other))
    );
    assert_eq!(
        browser
            .js("return document.getElementById('paused').hidden")
            .await,
        true
    );
}
