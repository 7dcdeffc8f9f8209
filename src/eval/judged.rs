//! Supports judged by hand, for frames that have no support labels (the shared NYUv2 test
//! frames: neither `support_labels.mat` nor instance maps for them are public). A judged
//! file names, for each object a reader judged without doubt, the region(s) that support it
//! and the support type; support accuracy is then counted over those objects only, as
//! [`super::score_frame`] counts it over labelled ones.
//!
//! The file is CSV with a header: `frame,region,class,supporter,type`, where `frame` is the
//! frame's name (`nyu-0433`), `region` the label region's id (the order of
//! `class-accuracy --regions`), `class` its class in the labels (checked, so a file that no
//! longer matches the frames' regions is refused rather than scored), `supporter` the
//! supporting region's id, several separated by `|` where one surface is split into several
//! regions (a wall behind a curtain, seen in pieces; any of them is right), or `hidden`, and
//! `type` `below` or `behind`. Lines starting with `#` are comments.
//!
//! Colours judged by hand ([`JudgedColours`]) are a CSV of `frame,region,class,colour`, with
//! `colour` one of the paper's eight colour attributes, for the objects whose colour is beyond
//! doubt.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::frame::support::SupportType;
use crate::regions::truth::RegionSupporter;

use super::SupportScore;

/// A judged file that cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum JudgedError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: empty (no header, no judged object)")]
    Empty { path: PathBuf },
    #[error("{path}, line {line}: {problem}")]
    Line {
        path: PathBuf,
        line: usize,
        problem: String,
    },
}

/// Who supports a judged object.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum JudgedSupporter {
    /// Any of these regions (one surface seen in pieces).
    Regions(Vec<usize>),
    /// Something not among the regions.
    Hidden,
}

/// One judged object.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct JudgedSupport {
    pub region: usize,
    /// Its class in the labels, as the file names it.
    pub class: String,
    pub supporter: JudgedSupporter,
    pub support_type: SupportType,
    /// The file's line, for messages.
    pub line: usize,
}

/// A judged file: the objects of each frame, by frame name (sorted).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct JudgedSupports {
    pub path: PathBuf,
    pub frames: BTreeMap<String, Vec<JudgedSupport>>,
}

impl JudgedSupports {
    /// Reads a judged file.
    pub fn read(path: &Path) -> Result<Self, JudgedError> {
        let text =
            crate::util::output::read_regular_string(path).map_err(|source| JudgedError::Io {
                path: path.to_path_buf(),
                source,
            })?;
        Self::parse(path, &text)
    }

    /// Parses a judged file's text; `path` names it in errors.
    pub fn parse(path: &Path, text: &str) -> Result<Self, JudgedError> {
        let bad = |line: usize, problem: String| JudgedError::Line {
            path: path.to_path_buf(),
            line,
            problem,
        };
        let mut out = Self {
            path: path.to_path_buf(),
            frames: BTreeMap::new(),
        };
        let mut header = false;
        // A byte-order mark before the header is no part of it.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let l = raw.trim();
            if l.is_empty() || l.starts_with('#') {
                continue;
            }
            let cells: Vec<&str> = l.split(',').map(str::trim).collect();
            if !header {
                if cells != ["frame", "region", "class", "supporter", "type"] {
                    return Err(bad(
                        line,
                        "the header must be `frame,region,class,supporter,type`".into(),
                    ));
                }
                header = true;
                continue;
            }
            let [frame, region, class, supporter, kind] = cells[..] else {
                return Err(bad(line, format!("{} cells, expected 5", cells.len())));
            };
            let id = |s: &str, what: &str| -> Result<usize, JudgedError> {
                s.parse::<usize>()
                    .map_err(|_| bad(line, format!("{what} `{s}` is not a region id")))
            };
            let region = id(region, "region")?;
            if matches!(class, "floor" | "wall" | "ceiling") {
                return Err(bad(
                    line,
                    format!(
                        "a {class}: support accuracy does not count floors, walls and ceilings; leave them out"
                    ),
                ));
            }
            let supporter = if supporter == "hidden" {
                JudgedSupporter::Hidden
            } else {
                let ids = supporter
                    .split('|')
                    .map(|s| id(s.trim(), "supporter"))
                    .collect::<Result<Vec<_>, _>>()?;
                if ids.contains(&region) {
                    return Err(bad(line, format!("region {region} supports itself")));
                }
                if ids.iter().enumerate().any(|(k, a)| ids[..k].contains(a)) {
                    return Err(bad(line, "a supporter is listed twice".into()));
                }
                JudgedSupporter::Regions(ids)
            };
            let support_type = match kind {
                "below" => SupportType::Below,
                "behind" => SupportType::Behind,
                other => {
                    return Err(bad(
                        line,
                        format!("support type `{other}`, expected `below` or `behind`"),
                    ));
                }
            };
            let objects = out.frames.entry(frame.to_owned()).or_default();
            if objects.iter().any(|o| o.region == region) {
                return Err(bad(
                    line,
                    format!("region {region} of {frame} is judged twice"),
                ));
            }
            objects.push(JudgedSupport {
                region,
                class: class.to_owned(),
                supporter,
                support_type,
                line,
            });
        }
        if !header {
            return Err(JudgedError::Empty {
                path: path.to_path_buf(),
            });
        }
        Ok(out)
    }

    /// The judged objects of frame `name`, checked against its label regions' classes
    /// (`class_names[r]`, the class of region `r` in the labels); an empty list where the file
    /// does not judge the frame.
    pub fn objects_of(
        &self,
        name: &str,
        class_names: &[&str],
    ) -> Result<&[JudgedSupport], JudgedError> {
        let Some(objects) = self.frames.get(name) else {
            return Ok(&[]);
        };
        for o in objects {
            check_region(&self.path, o.line, name, o.region, &o.class, class_names)?;
            if let JudgedSupporter::Regions(ids) = &o.supporter {
                for &r in ids {
                    if r >= class_names.len() {
                        return Err(JudgedError::Line {
                            path: self.path.clone(),
                            line: o.line,
                            problem: format!(
                                "{name} has {} regions, no region {r}",
                                class_names.len()
                            ),
                        });
                    }
                }
            }
        }
        Ok(objects)
    }
}

/// One object's colour, judged.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct JudgedColour {
    pub region: usize,
    pub class: String,
    pub colour: String,
    pub line: usize,
}

/// A file of judged colours: the objects of each frame, by frame name (sorted).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct JudgedColours {
    pub path: PathBuf,
    pub frames: BTreeMap<String, Vec<JudgedColour>>,
}

impl JudgedColours {
    /// Reads a file of judged colours.
    pub fn read(path: &Path) -> Result<Self, JudgedError> {
        let text =
            crate::util::output::read_regular_string(path).map_err(|source| JudgedError::Io {
                path: path.to_path_buf(),
                source,
            })?;
        Self::parse(path, &text)
    }

    /// Parses a file of judged colours; `path` names it in errors.
    pub fn parse(path: &Path, text: &str) -> Result<Self, JudgedError> {
        let bad = |line: usize, problem: String| JudgedError::Line {
            path: path.to_path_buf(),
            line,
            problem,
        };
        let colours = crate::frame::classes::COLOURS;
        let mut out = Self {
            path: path.to_path_buf(),
            frames: BTreeMap::new(),
        };
        let mut header = false;
        // A byte-order mark before the header is no part of it.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let l = raw.trim();
            if l.is_empty() || l.starts_with('#') {
                continue;
            }
            let cells: Vec<&str> = l.split(',').map(str::trim).collect();
            if !header {
                if cells != ["frame", "region", "class", "colour"] {
                    return Err(bad(
                        line,
                        "the header must be `frame,region,class,colour`".into(),
                    ));
                }
                header = true;
                continue;
            }
            let [frame, region, class, colour] = cells[..] else {
                return Err(bad(line, format!("{} cells, expected 4", cells.len())));
            };
            let region = region
                .parse::<usize>()
                .map_err(|_| bad(line, format!("region `{region}` is not a region id")))?;
            if !colours.contains(&colour) {
                return Err(bad(
                    line,
                    format!("colour `{colour}`, expected one of {}", colours.join(", ")),
                ));
            }
            let objects = out.frames.entry(frame.to_owned()).or_default();
            if objects.iter().any(|o| o.region == region) {
                return Err(bad(
                    line,
                    format!("region {region} of {frame} is judged twice"),
                ));
            }
            objects.push(JudgedColour {
                region,
                class: class.to_owned(),
                colour: colour.to_owned(),
                line,
            });
        }
        if !header {
            return Err(JudgedError::Empty {
                path: path.to_path_buf(),
            });
        }
        Ok(out)
    }

    /// The judged objects of frame `name`, checked against its label regions' classes as
    /// [`JudgedSupports::objects_of`] checks them.
    pub fn objects_of(
        &self,
        name: &str,
        class_names: &[&str],
    ) -> Result<&[JudgedColour], JudgedError> {
        let Some(objects) = self.frames.get(name) else {
            return Ok(&[]);
        };
        for o in objects {
            check_region(&self.path, o.line, name, o.region, &o.class, class_names)?;
        }
        Ok(objects)
    }
}

/// Region `region` of frame `name` exists and has class `class` in the labels.
fn check_region(
    path: &Path,
    line: usize,
    name: &str,
    region: usize,
    class: &str,
    class_names: &[&str],
) -> Result<(), JudgedError> {
    let problem = match class_names.get(region) {
        None => format!(
            "{name} has {} regions, no region {region}",
            class_names.len()
        ),
        Some(&c) if c != class => format!(
            "region {region} of {name} is `{c}` in the labels, the file says `{class}`: the \
             file was judged on other regions"
        ),
        Some(_) => return Ok(()),
    };
    Err(JudgedError::Line {
        path: path.to_path_buf(),
        line,
        problem,
    })
}

/// Support accuracy of the predicted supporters (`pred[r]` for region `r`) over the judged
/// objects.
#[must_use]
pub fn score_judged(pred: &[RegionSupporter], judged: &[JudgedSupport]) -> SupportScore {
    let mut s = SupportScore::default();
    for o in judged {
        s.objects += 1;
        let (right, right_type) = match (pred.get(o.region), &o.supporter) {
            (
                Some(RegionSupporter::Region {
                    region,
                    support_type,
                }),
                JudgedSupporter::Regions(ids),
            ) if ids.contains(region) => (true, *support_type == o.support_type),
            (Some(RegionSupporter::Hidden { support_type }), JudgedSupporter::Hidden) => {
                (true, *support_type == o.support_type)
            }
            _ => (false, false),
        };
        s.correct += usize::from(right);
        s.correct_with_type += usize::from(right_type);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILE: &str = "# judged by eye\nframe,region,class,supporter,type\n\
        nyu-0001,1,picture,0,behind\nnyu-0001,2,curtain,0|3,behind\nnyu-0001,4,lamp,hidden,below\n";

    #[test]
    fn a_judged_file_scores_the_objects_it_names() {
        let j = JudgedSupports::parse(Path::new("j.csv"), FILE).expect("parse");
        let classes = ["wall", "picture", "curtain", "wall", "lamp"];
        let objects = j.objects_of("nyu-0001", &classes).expect("regions match");
        assert_eq!(objects.len(), 3);
        assert!(j.objects_of("nyu-0002", &classes).expect("none").is_empty());
        let on = |region, support_type| RegionSupporter::Region {
            region,
            support_type,
        };
        let pred = [
            RegionSupporter::Unknown,
            on(0, SupportType::Below),
            on(3, SupportType::Behind),
            RegionSupporter::Unknown,
            RegionSupporter::Hidden {
                support_type: SupportType::Below,
            },
        ];
        let s = score_judged(&pred, objects);
        assert_eq!((s.objects, s.correct, s.correct_with_type), (3, 3, 2));
        let wrong = [RegionSupporter::Unknown, on(2, SupportType::Behind)];
        assert_eq!(score_judged(&wrong, objects).correct, 0);
    }

    #[test]
    fn judged_colours_are_read_and_checked() {
        let text =
            "frame,region,class,colour\nnyu-0001,1,picture,black\nnyu-0001,2,curtain,white\n";
        let j = JudgedColours::parse(Path::new("c.csv"), text).expect("parse");
        let objects = j
            .objects_of("nyu-0001", &["wall", "picture", "curtain"])
            .expect("regions match");
        assert_eq!(objects[1].colour, "white");
        let e = j
            .objects_of("nyu-0001", &["wall", "picture"])
            .expect_err("too few regions");
        assert!(e.to_string().contains("c.csv, line 3"), "{e}");
        let e = JudgedColours::parse(
            Path::new("c.csv"),
            "frame,region,class,colour\nf,1,a,purple\n",
        )
        .expect_err("not a colour attribute");
        assert!(e.to_string().contains("purple"), "{e}");
    }

    #[test]
    fn a_judged_file_that_does_not_match_its_frame_is_refused_with_its_line() {
        let j = JudgedSupports::parse(Path::new("j.csv"), FILE).expect("parse");
        let e = j
            .objects_of("nyu-0001", &["wall", "chair", "curtain", "wall", "lamp"])
            .expect_err("class differs");
        assert!(e.to_string().contains("j.csv, line 3"), "{e}");
        let e = j
            .objects_of("nyu-0001", &["wall", "picture", "curtain"])
            .expect_err("too few regions");
        assert!(e.to_string().contains("no region 3"), "{e}");
        for (text, says) in [
            ("frame,region\n", "header"),
            (
                "frame,region,class,supporter,type\nf,x,box,0,below\n",
                "not a region id",
            ),
            (
                "frame,region,class,supporter,type\nf,1,box,1,below\n",
                "supports itself",
            ),
            (
                "frame,region,class,supporter,type\nf,1,box,0,above\n",
                "support type",
            ),
            (
                "frame,region,class,supporter,type\nf,1,a,0,below\nf,1,a,0,below\n",
                "twice",
            ),
            (
                "\u{feff}frame,region,class,supporter,type\nf,1,a,0|0,below\n",
                "listed twice",
            ),
            (
                "frame,region,class,supporter,type\nf,1,wall,0,below\n",
                "leave them out",
            ),
            ("", "empty"),
        ] {
            let e = JudgedSupports::parse(Path::new("j.csv"), text).expect_err(says);
            assert!(e.to_string().contains(says), "{says}: {e}");
        }
    }
}
