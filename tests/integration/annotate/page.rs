//! The annotation page in a real browser (headless Chromium over WebDriver,
//! 127.0.0.1 only), on a directory of generated full-size frames without
//! annotations: a status changed by its key, a grasp point dragged with the
//! mouse, a missed fibre drawn by clicking along it — each saved at once;
//! after a reload the page shows them again, and the file on disk holds
//! exactly them (the other fibres still the analysis' unconfirmed
//! suggestions). Zoom keys zoom, and the image file is never changed.
//!
//! Set `FIBREGRASP_ANNOTATE_SCREENSHOT=annotate.png` to save what the
//! browser shows after the reload.

use std::time::Duration;

use fantoccini::actions::{InputSource, MouseActions, PointerAction, MOUSE_BUTTON_LEFT};
use fantoccini::Locator;
use fibregrasp::annotation::{self, Judgement};
use fibregrasp::contract::Status;
use serde_json::Value;

use super::api::{frames, AnnotatePage};
use crate::browser::Browser;

/// The client (viewport) coordinates of image point (x, y), by the SVG's own transform.
const TO_SCREEN: &str = "const m = document.getElementById('world').getScreenCTM(); \
     const p = new DOMPoint(arguments[0], arguments[1]).matrixTransform(m); return [p.x, p.y];";

/// The image point under client point (x, y).
const TO_IMAGE: &str = "const m = document.getElementById('world').getScreenCTM().inverse(); \
     const p = new DOMPoint(arguments[0], arguments[1]).matrixTransform(m); return [p.x, p.y];";

/// The table's rows: id, status, confirmed.
const ROWS: &str = "return [...document.querySelectorAll('#fibre-table tbody tr')].map((r) => \
     [Number(r.dataset.id), r.dataset.status, r.dataset.confirmed === 'true']);";

/// A browser on the page's address.
async fn open(page: &AnnotatePage) -> Browser {
    let browser = Browser::start().await;
    browser
        .client()
        .goto(&format!("http://{}/", page.addr))
        .await
        .unwrap();
    browser
}

async fn call(b: &Browser, script: &str, args: Vec<Value>) -> Value {
    b.client()
        .execute(script, args)
        .await
        .unwrap_or_else(|e| panic!("{script}: {e}"))
}

fn pair(v: &Value) -> [f64; 2] {
    [v[0].as_f64().unwrap(), v[1].as_f64().unwrap()]
}

async fn saves_reach(b: &Browser, n: u64) {
    b.until(
        &format!("save {n}"),
        &format!(
            "return Number(document.body.dataset.saves) >= {n} && document.body.dataset.saveState === 'saved'"
        ),
    )
    .await;
}

async fn press(b: &Browser, keys: &str) {
    b.client()
        .active_element()
        .await
        .unwrap()
        .send_keys(keys)
        .await
        .unwrap();
}

/// Clicks (down and up without moving) at each client point.
async fn click_at(b: &Browser, points: &[[f64; 2]]) {
    let mut mouse = MouseActions::new("mouse".into());
    for p in points {
        mouse = mouse
            .then(PointerAction::MoveTo {
                duration: None,
                x: p[0].round(),
                y: p[1].round(),
            })
            .then(PointerAction::Down {
                button: MOUSE_BUTTON_LEFT,
            })
            .then(PointerAction::Up {
                button: MOUSE_BUTTON_LEFT,
            })
            .then(PointerAction::Pause {
                duration: Duration::from_millis(700),
            });
    }
    b.client().perform_actions(mouse).await.unwrap();
}

#[tokio::test]
async fn the_page_keeps_a_status_a_dragged_grasp_point_and_a_drawn_fibre_across_a_reload() {
    let dir = tempfile::tempdir().unwrap();
    let paths = frames(dir.path(), 2, (2452, 2056));
    let image_bytes = std::fs::read(&paths[0]).unwrap();
    let page = AnnotatePage::start(dir.path());
    let browser = open(&page).await;
    browser
        .until(
            "the suggestions of the first image",
            "return document.body.dataset.loads === '1' && document.body.dataset.source === 'analysis' \
             && document.querySelectorAll('#fibre-table tbody tr').length > 0",
        )
        .await;
    let progress = browser
        .js("return document.getElementById('progress').textContent")
        .await;
    assert!(
        progress
            .as_str()
            .unwrap()
            .starts_with("image 1 of 2 · scene_00.png · fibres confirmed 0 / "),
        "{progress}"
    );
    let rows = browser.js(ROWS).await;
    let rows = rows.as_array().unwrap();
    assert!(rows.len() >= 3, "a fibre must stay untouched: {rows:?}");
    let graspable = rows
        .iter()
        .find(|r| r[1] == "graspable")
        .expect("a graspable suggestion")[0]
        .as_u64()
        .unwrap() as u32;
    let other = rows
        .iter()
        .map(|r| r[0].as_u64().unwrap() as u32)
        .find(|&id| id != graspable)
        .unwrap();

    // A status, by clicking the fibre's row and pressing its key (4: too_short).
    browser
        .client()
        .find(Locator::Css(&format!(
            "#fibre-table tbody tr[data-id='{other}']"
        )))
        .await
        .unwrap()
        .click()
        .await
        .unwrap();
    press(&browser, "4").await;
    saves_reach(&browser, 1).await;

    // A grasp point dragged with the mouse.
    let handle = format!("#handles circle[data-id='{graspable}'][data-k='0']");
    let at = call(
        &browser,
        &format!(
            "const r = document.querySelector(\"{handle}\").getBoundingClientRect(); \
                  return [r.left + r.width / 2, r.top + r.height / 2];"
        ),
        vec![],
    )
    .await;
    let from = pair(&at);
    let to = [from[0].round() + 23.0, from[1].round() + 17.0];
    let drag = MouseActions::new("mouse".into())
        .then(PointerAction::MoveTo {
            duration: None,
            x: from[0].round(),
            y: from[1].round(),
        })
        .then(PointerAction::Down {
            button: MOUSE_BUTTON_LEFT,
        })
        .then(PointerAction::MoveTo {
            duration: Some(Duration::from_millis(200)),
            x: from[0].round() + 10.0,
            y: from[1].round() + 8.0,
        })
        .then(PointerAction::MoveTo {
            duration: Some(Duration::from_millis(200)),
            x: to[0],
            y: to[1],
        })
        .then(PointerAction::Up {
            button: MOUSE_BUTTON_LEFT,
        });
    browser.client().perform_actions(drag).await.unwrap();
    saves_reach(&browser, 2).await;
    let dragged_to = pair(&call(&browser, TO_IMAGE, vec![to[0].into(), to[1].into()]).await);

    // A missed fibre, drawn by clicking along it in an empty corner, finished with Enter.
    press(&browser, "d").await;
    let drawn = [[60.0, 60.0], [160.0, 110.0], [260.0, 130.0]];
    let mut screen = Vec::new();
    for p in drawn {
        screen.push(pair(
            &call(&browser, TO_SCREEN, vec![p[0].into(), p[1].into()]).await,
        ));
    }
    click_at(&browser, &screen).await;
    let drawn: Vec<[f64; 2]> = {
        let mut v = Vec::new();
        for s in &screen {
            v.push(pair(
                &call(
                    &browser,
                    TO_IMAGE,
                    vec![s[0].round().into(), s[1].round().into()],
                )
                .await,
            ));
        }
        v
    };
    press(&browser, "\u{E007}").await; // Enter
    saves_reach(&browser, 3).await;

    // The file on disk: the three changes, the rest still unconfirmed suggestions.
    let path = annotation::path_for(&paths[0]);
    let a = annotation::read(&path, Some((2452, 2056))).expect("a valid annotation file");
    let by_id = |id: u32| a.fibres.iter().find(|f| f.id == id).unwrap();
    assert_eq!(by_id(other).status, Judgement::Object(Status::TooShort));
    assert_eq!(by_id(other).confirmed, Some(true));
    let g = by_id(graspable).grasp_px.expect("grasp points kept");
    assert!(
        (g[0][0] - dragged_to[0]).abs() < 1.0 && (g[0][1] - dragged_to[1]).abs() < 1.0,
        "grasp point at {:?}, dragged to {dragged_to:?}",
        g[0]
    );
    let new = a.fibres.iter().max_by_key(|f| f.id).unwrap();
    assert_eq!(
        new.id as usize,
        rows.len(),
        "the drawn fibre takes the next id"
    );
    assert_eq!(new.polyline_px.len(), 3, "{:?}", new.polyline_px);
    for (got, want) in new.polyline_px.iter().zip(&drawn) {
        assert!(
            (got[0] - want[0]).abs() < 1.0 && (got[1] - want[1]).abs() < 1.0,
            "vertex {got:?}, clicked at {want:?}"
        );
    }
    assert_eq!(new.confirmed, Some(true));
    let unconfirmed = a.fibres.iter().filter(|f| !f.is_confirmed()).count();
    assert_eq!(
        unconfirmed,
        rows.len() - 2,
        "only the two fibres touched are confirmed"
    );

    // Reloaded: the page opens the file, and shows what it holds.
    browser.client().refresh().await.unwrap();
    browser
        .until(
            "the annotation file after the reload",
            "return document.body.dataset.loads === '1' && document.body.dataset.source === 'file'",
        )
        .await;
    let shown = browser.js(ROWS).await;
    let want: Vec<Value> = a
        .fibres
        .iter()
        .map(|f| serde_json::json!([f.id, f.status.as_str(), f.is_confirmed()]))
        .collect();
    assert_eq!(shown.as_array().unwrap(), &want);
    let handle_at = call(
        &browser,
        &format!("const c = document.querySelector(\"{handle}\"); return [Number(c.getAttribute('cx')), Number(c.getAttribute('cy'))];"),
        vec![],
    )
    .await;
    assert_eq!(pair(&handle_at), g[0]);
    let progress = browser
        .js("return document.getElementById('progress').textContent")
        .await;
    assert!(
        progress
            .as_str()
            .unwrap()
            .contains(&format!("fibres confirmed 3 / {}", a.fibres.len())),
        "{progress}"
    );

    if let Ok(path) = std::env::var("FIBREGRASP_ANNOTATE_SCREENSHOT") {
        let png = browser.client().screenshot().await.unwrap();
        std::fs::write(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(path),
            png,
        )
        .unwrap();
    }

    // Zoom in by key, and back to the whole frame.
    let scale = |v: Value| v.as_str().unwrap().parse::<f64>().unwrap();
    let fitted = scale(
        browser
            .js("return document.getElementById('stage').dataset.scale")
            .await,
    );
    press(&browser, "+").await;
    let zoomed = scale(
        browser
            .js("return document.getElementById('stage').dataset.scale")
            .await,
    );
    assert!((zoomed / fitted - 1.5).abs() < 1e-6, "{fitted} → {zoomed}");
    press(&browser, "0").await;
    let back = scale(
        browser
            .js("return document.getElementById('stage').dataset.scale")
            .await,
    );
    assert!((back - fitted).abs() < 1e-9);

    assert_eq!(
        std::fs::read(&paths[0]).unwrap(),
        image_bytes,
        "the image was changed"
    );
    browser.close().await;
}

/// The fibres' polylines as the page draws them, by id.
async fn drawn_lines(b: &Browser) -> Vec<(u32, Vec<[f64; 2]>)> {
    let v = b
        .js("return [...document.querySelectorAll('#fibres g')].map((g) => [Number(g.dataset.id), \
             g.querySelector('polyline.line').getAttribute('points').split(' ').map((p) => p.split(',').map(Number))]);")
        .await;
    v.as_array()
        .unwrap()
        .iter()
        .map(|f| {
            let line = f[1].as_array().unwrap().iter().map(pair).collect();
            (f[0].as_u64().unwrap() as u32, line)
        })
        .collect()
}

/// The point half-way along a polyline.
fn halfway(line: &[[f64; 2]]) -> [f64; 2] {
    let d = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
    let total: f64 = line.windows(2).map(|w| d(w[0], w[1])).sum();
    let mut left = total / 2.0;
    for w in line.windows(2) {
        let l = d(w[0], w[1]);
        if left <= l && l > 0.0 {
            let t = left / l;
            return [
                w[0][0] + t * (w[1][0] - w[0][0]),
                w[0][1] + t * (w[1][1] - w[0][1]),
            ];
        }
        left -= l;
    }
    line[line.len() - 1]
}

#[tokio::test]
async fn the_page_cuts_groups_merges_and_undoes_and_saves_each() {
    let dir = tempfile::tempdir().unwrap();
    let paths = frames(dir.path(), 1, (1200, 1000));
    let page = AnnotatePage::start(dir.path());
    let browser = open(&page).await;
    browser
        .until(
            "the suggestions",
            "return document.body.dataset.source === 'analysis' \
             && document.querySelectorAll('#fibre-table tbody tr').length > 0",
        )
        .await;
    let before = drawn_lines(&browser).await;
    let n = before.len();
    let length = |l: &[[f64; 2]]| -> f64 {
        l.windows(2)
            .map(|w| (w[0][0] - w[1][0]).hypot(w[0][1] - w[1][1]))
            .sum()
    };
    let (target, line) = before
        .iter()
        .max_by(|a, b| length(&a.1).total_cmp(&length(&b.1)))
        .cloned()
        .unwrap();
    let read = || annotation::read(&annotation::path_for(&paths[0]), Some((1200, 1000))).unwrap();
    let row = |id: u32| format!("#fibre-table tbody tr[data-id='{id}']");

    // Cut: the longest fibre, at its middle, into two that touch.
    browser
        .client()
        .find(Locator::Css(&row(target)))
        .await
        .unwrap()
        .click()
        .await
        .unwrap();
    press(&browser, "c").await;
    let middle = halfway(&line);
    let at = pair(
        &call(
            &browser,
            TO_SCREEN,
            vec![middle[0].into(), middle[1].into()],
        )
        .await,
    );
    click_at(&browser, &[at]).await;
    saves_reach(&browser, 1).await;
    let a = read();
    assert_eq!(a.fibres.len(), n + 1);
    let first = a.fibres.iter().find(|f| f.id == target).unwrap();
    let second = a.fibres.iter().find(|f| f.id as usize == n).unwrap();
    assert!(
        first.group.is_some() && first.group == second.group,
        "{first:?} {second:?}"
    );
    assert_eq!(first.polyline_px.last(), second.polyline_px.first());
    assert_eq!(first.polyline_px.first(), line.first());
    assert_eq!(second.polyline_px.last(), line.last());

    // Undone: as the analysis suggested.
    press(&browser, "z").await;
    saves_reach(&browser, 2).await;
    let a = read();
    assert_eq!(a.fibres.len(), n);
    assert_eq!(
        a.fibres
            .iter()
            .find(|f| f.id == target)
            .unwrap()
            .polyline_px,
        line
    );
    assert_eq!(
        a.fibres.iter().find(|f| f.id == target).unwrap().group,
        None
    );

    // Grouped: two fibres chosen with a click and a Shift-click.
    let (x, y) = (before[0].0, before[1].0);
    browser
        .client()
        .find(Locator::Css(&row(x)))
        .await
        .unwrap()
        .click()
        .await
        .unwrap();
    browser
        .js(&format!(
            "document.querySelector(\"{}\").dispatchEvent(new MouseEvent('click', {{bubbles: true, shiftKey: true}})); return true",
            row(y)
        ))
        .await;
    press(&browser, "g").await;
    saves_reach(&browser, 3).await;
    let a = read();
    let group_of = |id: u32| a.fibres.iter().find(|f| f.id == id).unwrap().group;
    assert!(group_of(x).is_some() && group_of(x) == group_of(y));

    // Merged into the first: one fibre with the vertices of both.
    press(&browser, "m").await;
    saves_reach(&browser, 4).await;
    let a = read();
    assert_eq!(a.fibres.len(), n - 1);
    assert!(a.fibres.iter().all(|f| f.id != y));
    let merged = a.fibres.iter().find(|f| f.id == x).unwrap();
    assert_eq!(
        merged.polyline_px.len(),
        before[0].1.len() + before[1].1.len()
    );

    // And the page shows the file after a reload.
    browser.client().refresh().await.unwrap();
    browser
        .until("the file", "return document.body.dataset.source === 'file'")
        .await;
    let shown: Vec<u32> = drawn_lines(&browser).await.iter().map(|f| f.0).collect();
    let saved: Vec<u32> = a.fibres.iter().map(|f| f.id).collect();
    assert_eq!(shown, saved);
    browser.close().await;
}

#[tokio::test]
async fn two_tabs_saving_one_image_meet_the_conflict_and_merge_both_keeps_both_fibres() {
    let dir = tempfile::tempdir().unwrap();
    let paths = frames(dir.path(), 1, (1200, 1000));
    let page = AnnotatePage::start(dir.path());
    let tabs = [open(&page).await, open(&page).await];
    for tab in &tabs {
        tab.until(
            "the suggestions",
            "return document.body.dataset.source === 'analysis' \
             && document.querySelectorAll('#fibre-table tbody tr').length > 0",
        )
        .await;
    }
    let rows = tabs[0].js(ROWS).await;
    let ids: Vec<u32> = rows
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r[1] != "not_object")
        .map(|r| r[0].as_u64().unwrap() as u32)
        .collect();
    assert!(ids.len() >= 2, "two fibres to change: {rows}");
    // Each tab marks another fibre not an object (key 7); tab 1 saves first.
    for (tab, id) in tabs.iter().zip([ids[0], ids[1]]) {
        tab.client()
            .find(Locator::Css(&format!(
                "#fibre-table tbody tr[data-id='{id}']"
            )))
            .await
            .unwrap()
            .click()
            .await
            .unwrap();
        press(tab, "7").await;
        if id == ids[0] {
            saves_reach(tab, 1).await;
        }
    }
    // Tab 2's save was made from the version before tab 1's: refused, shown.
    tabs[1]
        .until(
            "the conflict banner",
            "return document.body.dataset.saveState === 'conflict' \
             && !document.getElementById('conflict').hidden",
        )
        .await;
    let read = || annotation::read(&annotation::path_for(&paths[0]), Some((1200, 1000))).unwrap();
    let status_of = |a: &annotation::Annotation, id: u32| {
        a.fibres.iter().find(|f| f.id == id).map(|f| f.status)
    };
    let on_disk = read();
    assert_eq!(status_of(&on_disk, ids[0]), Some(Judgement::NotObject));
    assert_ne!(status_of(&on_disk, ids[1]), Some(Judgement::NotObject));
    // Merge both: tab 1's change and tab 2's, saved.
    tabs[1]
        .client()
        .find(Locator::Id("c-merge"))
        .await
        .unwrap()
        .click()
        .await
        .unwrap();
    tabs[1]
        .until(
            "the merge saved",
            "return document.body.dataset.saveState === 'saved' \
             && document.getElementById('conflict').hidden",
        )
        .await;
    let merged = read();
    assert_eq!(status_of(&merged, ids[0]), Some(Judgement::NotObject));
    assert_eq!(status_of(&merged, ids[1]), Some(Judgement::NotObject));
    assert_eq!(merged.fibres.len(), on_disk.fibres.len());
}
