//! Obstacle files: one obstacle per line, `circle = x=,y=,radius=[,label=]` or
//! `polygon = pts={x,y:x,y:...}[,label=]`; `//` comments and blank lines are ignored.
//! Unlabelled obstacles are named `obs_<line>`. An obstacle may have `top_depth=` (a rock from
//! the seabed up to that depth); without it, it spans the water column.

use std::path::{Path, PathBuf};

use dcf::Obstacle;

use crate::contact::parse_contact;

/// An obstacle with its name.
#[derive(Debug, Clone, PartialEq)]
pub struct LabeledObstacle {
    pub obstacle: Obstacle,
    pub label: String,
    /// The depth of its top \[m, positive down\]; None: it spans the water column.
    pub top_depth: Option<f64>,
}

#[derive(Debug, thiserror::Error)]
pub enum ObstacleFileError {
    #[error("{}: cannot read obstacle file: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}:{line}: {message} (hint: {hint})", path.display())]
    Line {
        path: PathBuf,
        line: usize,
        message: String,
        hint: &'static str,
    },
}

/// Reads an obstacle file.
pub fn load_obstacles(path: &Path) -> Result<Vec<LabeledObstacle>, ObstacleFileError> {
    let text = std::fs::read_to_string(path).map_err(|source| ObstacleFileError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_obstacles(&text, path)
}

/// Parses obstacle-file text; `path` names it in errors.
pub fn parse_obstacles(text: &str, path: &Path) -> Result<Vec<LabeledObstacle>, ObstacleFileError> {
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let t = raw.split("//").next().unwrap_or("").trim();
        if t.is_empty() {
            continue;
        }
        let err = |message: String, hint| ObstacleFileError::Line {
            path: path.to_path_buf(),
            line,
            message,
            hint,
        };
        let Some((kind, spec)) = t.split_once('=') else {
            return Err(err(
                format!("`{t}` is not `circle = ...` or `polygon = ...`"),
                "write circle = x=1,y=2,radius=3",
            ));
        };
        let kind = kind.trim().to_ascii_lowercase();
        let spec = spec.trim();
        let c = parse_contact(spec).map_err(|e| {
            err(
                format!("{kind}: {e}"),
                "see docs/obstacles.md for the format",
            )
        })?;
        let ok = matches!(
            (kind.as_str(), &c.obstacle),
            ("circle", Obstacle::Circle(_)) | ("polygon", Obstacle::Polygon(_))
        );
        if !ok {
            return Err(err(
                format!("`{kind}` does not match its spec"),
                "a circle has x=,y=,radius=; a polygon has pts={x,y:...}",
            ));
        }
        let label = c.label.unwrap_or_else(|| format!("obs_{line}"));
        if out.iter().any(|o: &LabeledObstacle| o.label == label) {
            return Err(err(
                format!("label `{label}` is used twice"),
                "every obstacle needs its own label",
            ));
        }
        out.push(LabeledObstacle {
            obstacle: c.obstacle,
            label,
            top_depth: c.top_depth,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_circles_and_polygons() {
        let text = "// field\ncircle = x=10,y=0,radius=2,label=a\n\npolygon = pts={20,-2:24,-2:24,2:20,2} // box\ncircle = x=5,y=5,radius=1,top_depth=8\n";
        let obs = parse_obstacles(text, Path::new("f.txt")).unwrap();
        assert_eq!(obs.len(), 3);
        assert_eq!(obs[0].label, "a");
        assert_eq!(obs[1].label, "obs_4");
        assert_eq!((obs[0].top_depth, obs[2].top_depth), (None, Some(8.0)));
    }

    #[test]
    fn errors_name_file_and_line() {
        for (text, line) in [
            ("circle = x=1,y=1,radius=1\nblob\n", 2),
            ("\n\ncircle = x=1,y=1\n", 3),
            ("polygon = x=1,y=1,radius=1\n", 1),
            (
                "circle = x=1,y=1,radius=1,label=a\ncircle = x=5,y=1,radius=1,label=a\n",
                2,
            ),
        ] {
            let e = parse_obstacles(text, Path::new("f.txt")).unwrap_err();
            let s = e.to_string();
            assert!(s.starts_with(&format!("f.txt:{line}:")), "{s}");
        }
    }
}
