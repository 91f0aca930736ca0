//! `package://NAME/rest` mesh URIs resolved as ROS resolves them.
//!
//! A ROS description package (`ur_description`, `franka_description`, …)
//! names its meshes `package://NAME/meshes/…`. [`PackageSearch`] finds
//! package `NAME` in these places, in this order, and takes the first
//! candidate file that exists:
//!
//! 1. **named packages** ([`PackageSearch::named`]): `NAME → dir`, the
//!    scenario's `[robot] packages`; the file is `dir/rest`;
//! 2. **package directories** ([`PackageSearch::package_dirs`]), Pinocchio's
//!    `package_dirs` of `buildModelFromUrdf`: directories that hold
//!    packages; the file is `dir/NAME/rest`;
//! 3. **`ROS_PACKAGE_PATH`** (ROS 1's, read by [`PackageSearch::from_env`]):
//!    each entry is crawled, as `rospack` does, for a directory with a
//!    `package.xml` whose `<name>` is `NAME`; the crawl does not enter a
//!    package, hidden directories, or more than [`CRAWL_DEPTH`] levels;
//! 4. **`AMENT_PREFIX_PATH`** (ROS 2's): the file is
//!    `prefix/share/NAME/rest`.
//!
//! A URI that resolves nowhere gives every place it tried
//! ([`SearchedPlace`]), for the load's warning or error to name.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// How deep a `ROS_PACKAGE_PATH` entry is crawled for packages.
pub const CRAWL_DEPTH: usize = 6;

/// Where `package://` URIs are looked for. `Default` is
/// [`PackageSearch::from_env`]: no named package or package directory, and
/// the environment's `ROS_PACKAGE_PATH` and `AMENT_PREFIX_PATH`.
#[derive(Clone, Debug, PartialEq)]
pub struct PackageSearch {
    /// Packages by name: `(NAME, the package's own directory)`.
    pub named: Vec<(String, PathBuf)>,
    /// Directories that hold packages as subdirectories (Pinocchio's
    /// `package_dirs`).
    pub package_dirs: Vec<PathBuf>,
    /// `ROS_PACKAGE_PATH`'s entries, crawled for `package.xml`.
    pub ros_package_path: Vec<PathBuf>,
    /// `AMENT_PREFIX_PATH`'s prefixes, each with packages in `share/`.
    pub ament_prefix_path: Vec<PathBuf>,
}

impl Default for PackageSearch {
    fn default() -> Self {
        Self::from_env()
    }
}

/// Which mechanism a place was searched by.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PackageSource {
    /// A mesh path that is not a `package://` URI (relative to the URDF's
    /// folder, or absolute).
    File,
    /// [`PackageSearch::named`].
    Named,
    /// [`PackageSearch::package_dirs`].
    PackageDir,
    /// [`PackageSearch::ros_package_path`].
    RosPackagePath,
    /// [`PackageSearch::ament_prefix_path`].
    AmentPrefixPath,
}

impl std::fmt::Display for PackageSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            PackageSource::File => "file",
            PackageSource::Named => "named package",
            PackageSource::PackageDir => "package directory",
            PackageSource::RosPackagePath => "ROS_PACKAGE_PATH",
            PackageSource::AmentPrefixPath => "AMENT_PREFIX_PATH",
        })
    }
}

/// One place a mesh was looked for: a candidate file, or (for a
/// `ROS_PACKAGE_PATH` entry without the package) the directory crawled.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchedPlace {
    /// The mechanism.
    pub via: PackageSource,
    /// The file or directory.
    pub path: PathBuf,
}

/// The places a mesh was searched, written for a message: `via: path`, or
/// what was not given at all.
pub struct Searched<'a>(pub &'a [SearchedPlace]);

impl std::fmt::Display for Searched<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.0.is_empty() {
            return f.write_str(
                "nothing: no [robot] packages or package_dirs given, \
                 and ROS_PACKAGE_PATH and AMENT_PREFIX_PATH are unset",
            );
        }
        for (i, p) in self.0.iter().enumerate() {
            if i > 0 {
                f.write_str("; ")?;
            }
            write!(f, "{}: {}", p.via, p.path.display())?;
        }
        Ok(())
    }
}

impl PackageSearch {
    /// Nothing to search: `package://` resolves nowhere.
    pub fn none() -> Self {
        Self {
            named: Vec::new(),
            package_dirs: Vec::new(),
            ros_package_path: Vec::new(),
            ament_prefix_path: Vec::new(),
        }
    }

    /// The environment's `ROS_PACKAGE_PATH` and `AMENT_PREFIX_PATH`, split
    /// as `PATH` is (`:` on Unix); empty entries are dropped.
    pub fn from_env() -> Self {
        let split = |var: &str| -> Vec<PathBuf> {
            std::env::var_os(var)
                .map(|v| {
                    std::env::split_paths(&v)
                        .filter(|p| !p.as_os_str().is_empty())
                        .collect()
                })
                .unwrap_or_default()
        };
        Self {
            ros_package_path: split("ROS_PACKAGE_PATH"),
            ament_prefix_path: split("AMENT_PREFIX_PATH"),
            ..Self::none()
        }
    }

    /// Adds package `name` at `dir` (its own directory).
    pub fn package(mut self, name: impl Into<String>, dir: impl Into<PathBuf>) -> Self {
        self.named.push((name.into(), dir.into()));
        self
    }
}

/// `package://NAME/rest` split, or None for another URI. `rest` stays
/// inside the package as ROS's string join keeps it: `package://p//a` is
/// `p`'s `a`, not the absolute `/a`.
pub(super) fn split_package_uri(uri: &str) -> Option<(&str, &str)> {
    let rest = uri.strip_prefix("package://")?;
    let (name, path) = rest.split_once('/').unwrap_or((rest, ""));
    Some((name, path.trim_start_matches('/')))
}

/// One load's resolver: the search, with each `ROS_PACKAGE_PATH` entry
/// crawled once, its packages' names read once.
pub(super) struct Resolver<'a> {
    search: &'a PackageSearch,
    /// Per entry: its packages as `(name, folder)`.
    crawled: HashMap<PathBuf, Vec<(String, PathBuf)>>,
}

impl<'a> Resolver<'a> {
    pub(super) fn new(search: &'a PackageSearch) -> Self {
        Self {
            search,
            crawled: HashMap::new(),
        }
    }

    /// The first existing file for `package://name/rest`, or every place
    /// tried. An empty name or path tries nothing.
    pub(super) fn resolve(
        &mut self,
        name: &str,
        rest: &str,
    ) -> Result<PathBuf, Vec<SearchedPlace>> {
        let mut searched = Vec::new();
        if name.is_empty() || rest.is_empty() {
            return Err(searched);
        }
        let s = self.search;
        let named = s
            .named
            .iter()
            .filter(|(n, _)| n == name)
            .map(|(_, d)| d.clone());
        let dirs = s.package_dirs.iter().map(|d| d.join(name));
        let candidates = named
            .map(|d| (PackageSource::Named, d))
            .chain(dirs.map(|d| (PackageSource::PackageDir, d)));
        if let Some(p) = first_file(candidates, rest, &mut searched) {
            return Ok(p);
        }
        for entry in &s.ros_package_path {
            let found = self.crawled.entry(entry.clone()).or_insert_with(|| {
                crawl(entry)
                    .into_iter()
                    .filter_map(|d| Some((package_name(&d)?, d)))
                    .collect()
            });
            let mut packages = found.iter().filter(|(n, _)| n == name).peekable();
            if packages.peek().is_none() {
                searched.push(SearchedPlace {
                    via: PackageSource::RosPackagePath,
                    path: entry.clone(),
                });
            }
            let c = packages.map(|(_, d)| (PackageSource::RosPackagePath, d.clone()));
            if let Some(p) = first_file(c, rest, &mut searched) {
                return Ok(p);
            }
        }
        let ament = s
            .ament_prefix_path
            .iter()
            .map(|p| (PackageSource::AmentPrefixPath, p.join("share").join(name)));
        first_file(ament, rest, &mut searched).ok_or(searched)
    }
}

/// The first `dir/rest` that is a file; each tried is recorded.
fn first_file(
    dirs: impl Iterator<Item = (PackageSource, PathBuf)>,
    rest: &str,
    searched: &mut Vec<SearchedPlace>,
) -> Option<PathBuf> {
    for (via, dir) in dirs {
        let path = dir.join(rest);
        if path.is_file() {
            return Some(path);
        }
        searched.push(SearchedPlace { via, path });
    }
    None
}

/// The package directories below `root` (itself included): those with a
/// `package.xml`, not entered further.
fn crawl(root: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let mut stack = vec![(root.to_path_buf(), 0)];
    while let Some((dir, depth)) = stack.pop() {
        if dir.join("package.xml").is_file() {
            found.push(dir);
            continue;
        }
        if depth >= CRAWL_DEPTH {
            continue;
        }
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        let mut subdirs: Vec<PathBuf> = entries
            .filter_map(Result::ok)
            .filter(|e| !e.file_name().to_string_lossy().starts_with('.'))
            .map(|e| e.path())
            .filter(|p| p.is_dir())
            .collect();
        // Sorted, so that of two packages with one name the same one wins
        // on every file system.
        subdirs.sort();
        stack.extend(subdirs.into_iter().rev().map(|d| (d, depth + 1)));
    }
    found
}

/// The `<name>` of `dir/package.xml`, or the directory's name when the
/// manifest has none.
fn package_name(dir: &Path) -> Option<String> {
    let text = std::fs::read_to_string(dir.join("package.xml")).ok()?;
    let named = text
        .split_once("<name>")
        .and_then(|(_, r)| r.split_once("</name>"))
        .map(|(n, _)| n.trim().to_string())
        .filter(|n| !n.is_empty());
    named.or_else(|| Some(dir.file_name()?.to_string_lossy().into_owned()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_package_uri_splits_into_its_name_and_path() {
        assert_eq!(
            split_package_uri("package://ur_description/meshes/a.stl"),
            Some(("ur_description", "meshes/a.stl"))
        );
        assert_eq!(split_package_uri("package://only"), Some(("only", "")));
        assert_eq!(
            split_package_uri("package://p//etc/a"),
            Some(("p", "etc/a"))
        );
        assert_eq!(split_package_uri("file:///a.stl"), None);
    }

    #[test]
    fn a_manifest_names_its_package_whatever_its_folder() {
        let dir = std::env::temp_dir().join(format!("delayref-pkgname-{}", std::process::id()));
        let pkg = dir.join("src").join("folder_name");
        std::fs::create_dir_all(&pkg).unwrap();
        std::fs::write(
            pkg.join("package.xml"),
            "<package format=\"3\">\n  <name> real_name </name>\n</package>\n",
        )
        .unwrap();
        assert_eq!(package_name(&pkg).as_deref(), Some("real_name"));
        assert_eq!(crawl(&dir), vec![pkg.clone()]);
        std::fs::write(pkg.join("package.xml"), "<package/>").unwrap();
        assert_eq!(package_name(&pkg).as_deref(), Some("folder_name"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
