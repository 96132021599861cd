//! `metrics.md`: every metric of `GET /metrics`, read from what
//! [`crate::metrics::render`] writes for a service that has just started
//! (its `# HELP`, `# TYPE` and label names, never its values).

use std::sync::Arc;
use std::time::Duration;

use super::table;
use crate::analysis::params::AnalysisParams;
use crate::hub::{Hub, HubParts, HubSettings};
use crate::server::Responses;

/// The page.
pub fn page() -> String {
    let hub = Arc::new(Hub::new(
        HubSettings {
            source_kind: "sim".into(),
            source_description: "reference".into(),
            params: AnalysisParams::default(),
            allow_set_params: false,
            subscriber_queue: 1,
            stale_after: Duration::from_secs(2),
            timing_window: 1,
        },
        HubParts::default(),
    ));
    let responses = Responses::new(hub, Arc::default());
    // One request, so that the requests' family shows its labels.
    responses.clients().requests.record("status", None);
    let text = crate::metrics::render(&responses);
    let mut out = String::from(
        "# Metrics\n\n\
         `GET /metrics` on the live page's listener, and alone on `[metrics] listen` when\n\
         set, answers the Prometheus text format with the page's `Host` check and, with\n\
         `[server] token`, its token (`Authorization: Bearer TOKEN`). Every figure is read\n\
         at the scrape from where `status` reads it.\n\n",
    );
    out.push_str(&table(
        &["metric", "type", "labels", "what"],
        &families(&text)
            .into_iter()
            .map(|f| {
                let labels = f
                    .labels
                    .iter()
                    .map(|l| format!("`{l}`"))
                    .collect::<Vec<_>>()
                    .join(", ");
                vec![format!("`{}`", f.sample_name()), f.kind, labels, f.help]
            })
            .collect::<Vec<_>>(),
    ));
    out.trim_end().to_string() + "\n"
}

/// One metric family of the text format.
#[derive(Debug, Default)]
struct Family {
    name: String,
    kind: String,
    help: String,
    labels: Vec<String>,
}

impl Family {
    /// The name its samples carry (`_total` for a counter).
    fn sample_name(&self) -> String {
        match self.kind.as_str() {
            "counter" if !self.name.ends_with("_total") => format!("{}_total", self.name),
            _ => self.name.clone(),
        }
    }
}

/// The families of a scrape, in its order.
fn families(text: &str) -> Vec<Family> {
    let mut out: Vec<Family> = Vec::new();
    let find = |out: &mut Vec<Family>, name: &str| -> usize {
        match out.iter().position(|f| f.name == name) {
            Some(i) => i,
            None => {
                out.push(Family {
                    name: name.into(),
                    ..Family::default()
                });
                out.len() - 1
            }
        }
    };
    for line in text.lines() {
        if let Some(rest) = line.strip_prefix("# HELP ") {
            let (name, help) = rest.split_once(' ').unwrap_or((rest, ""));
            let i = find(&mut out, name);
            out[i].help = help.trim_end_matches('.').to_string() + ".";
        } else if let Some(rest) = line.strip_prefix("# TYPE ") {
            let (name, kind) = rest.split_once(' ').unwrap_or((rest, ""));
            let i = find(&mut out, name);
            out[i].kind = kind.into();
        } else if !line.starts_with('#') {
            let series = line.rsplit_once(' ').map_or(line, |(s, _)| s);
            let (sample, labels) = match series.split_once('{') {
                Some((s, l)) => (s, l.trim_end_matches('}')),
                None => (series, ""),
            };
            let Some(f) = out
                .iter_mut()
                .filter(|f| sample.starts_with(f.name.as_str()))
                .max_by_key(|f| f.name.len())
            else {
                continue;
            };
            for pair in labels.split(',').filter(|p| !p.is_empty()) {
                let name = pair.split('=').next().unwrap_or(pair).to_string();
                if name != "le" && !f.labels.contains(&name) {
                    f.labels.push(name);
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn families_have_their_type_help_and_label_names() {
        let text = "# HELP x_requests Requests.\n# TYPE x_requests counter\n\
                    x_requests_total{cmd=\"a\",code=\"ok\"} 1\n\
                    # HELP x_seconds Time\n# TYPE x_seconds histogram\n\
                    x_seconds_bucket{le=\"1\"} 0\nx_seconds_sum 0\n";
        let f = families(text);
        assert_eq!(f.len(), 2);
        assert_eq!(
            (f[0].sample_name(), f[0].kind.as_str(), f[0].labels.clone()),
            (
                "x_requests_total".to_string(),
                "counter",
                vec!["cmd".to_string(), "code".into()]
            )
        );
        assert_eq!((f[1].help.as_str(), f[1].labels.len()), ("Time.", 0));
    }
}
