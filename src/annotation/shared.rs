//! Images that would share one annotation file: the stored name keeps only
//! the image's stem (`<stem>.annotation.json`, the shared format), so `x.png`
//! beside `x.tif` cannot both be annotated. They are found here, so that
//! `annotate` refuses both and `eval`/`tune` stop, each naming the other.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::document::path_for;

/// The annotation files that more than one of `images` would be stored
/// in, each with the images (sorted) that would share it.
///
/// ```
/// use std::path::{Path, PathBuf};
/// use fibregrasp::annotation::shared_annotations;
/// let images: Vec<PathBuf> = ["x.png", "x.tif", "y.png"].map(PathBuf::from).into();
/// let shared = shared_annotations(&images);
/// assert_eq!(shared.len(), 1);
/// assert_eq!(shared[Path::new("x.annotation.json")], images[..2]);
/// ```
pub fn shared_annotations(images: &[PathBuf]) -> BTreeMap<PathBuf, Vec<PathBuf>> {
    let mut by_file: BTreeMap<PathBuf, Vec<PathBuf>> = BTreeMap::new();
    for image in images {
        by_file
            .entry(path_for(image))
            .or_default()
            .push(image.clone());
    }
    by_file.retain(|_, v| {
        v.sort();
        v.len() > 1
    });
    by_file
}

/// Why `image` is refused when it shares its annotation file with
/// `others`: the other images' names and the file's.
pub fn shared_reason(image: &Path, others: &[PathBuf]) -> String {
    let name = |p: &Path| {
        p.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    let others: Vec<String> = others
        .iter()
        .filter(|o| o.as_path() != image)
        .map(|o| name(o))
        .collect();
    format!(
        "shares its annotation file {} with {}: rename one of them",
        name(&path_for(image)),
        others.join(" and ")
    )
}
