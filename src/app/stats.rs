//! Annotation statistics the viewer records (issue 19): per frame, the objects the annotator
//! corrected (supporter, support type, class) against the inference the frame opened with,
//! and the seconds the frame was open until it was marked verified.

use std::collections::BTreeMap;
use std::time::Instant;

use support_graph::graph::annotation::Annotation;
use support_graph::regions::truth::RegionSupporter;
use support_graph::support::energy::FrameInference;

/// Objects corrected on one frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Corrections {
    /// The supporter set to another object, hidden or the floor.
    pub supporter: usize,
    /// The same supporter, the other support type.
    pub support_type: usize,
    pub class: usize,
}

/// Where a supporter points, its type aside.
fn target(s: RegionSupporter) -> (u8, usize) {
    match s {
        RegionSupporter::Region { region, .. } => (0, region),
        RegionSupporter::Hidden { .. } => (1, 0),
        RegionSupporter::Floor => (2, 0),
        RegionSupporter::Unknown => (3, 0),
    }
}

/// The annotator's corrections of `annotation` against `inference` (over the frame's base
/// regions): objects whose supporter or class the annotator set (held) and that differ from
/// what inference said. What inference changes again around held answers is not counted;
/// drawn and merged objects, which have no single inferred region, count where the annotator
/// set their supporter or class.
pub fn corrections(annotation: &Annotation, inference: Option<&FrameInference>) -> Corrections {
    let mut c = Corrections::default();
    // The object made of base region `b` alone, as inference named supporters by region.
    let object_of_base = |b: usize| {
        annotation
            .live_objects()
            .find(|(_, o)| o.parts == [b] && o.drawn_box.is_none())
            .map(|(k, _)| k)
    };
    for (_, o) in annotation.live_objects() {
        let inferred = match (o.parts.as_slice(), o.drawn_box, inference) {
            ([b], None, Some(inf)) => inf.regions.iter().find(|r| r.region == *b),
            _ => None,
        };
        if o.class_held && inferred.is_none_or(|ri| ri.class != o.class) {
            c.class += 1;
        }
        if !o.supporter_held {
            continue;
        }
        let Some(ri) = inferred else {
            c.supporter += 1;
            continue;
        };
        // Inference's supporter as an object of the annotation.
        let was = match ri.supporter {
            RegionSupporter::Region {
                region,
                support_type,
            } => match object_of_base(region) {
                Some(s) => RegionSupporter::Region {
                    region: s,
                    support_type,
                },
                None => RegionSupporter::Unknown,
            },
            s => s,
        };
        if target(was) != target(o.supporter) {
            c.supporter += 1;
        } else if was.support_type() != o.supporter.support_type() {
            c.support_type += 1;
        }
    }
    c
}

/// Seconds each frame has been open in this session, and when the open one was opened.
#[derive(Debug, Default)]
pub struct AnnotationClock {
    open: Option<(usize, Instant)>,
    spent: BTreeMap<usize, f64>,
}

impl AnnotationClock {
    /// Frame `index` opens (the one open before stops counting).
    pub fn open(&mut self, index: usize) {
        self.close();
        self.open = Some((index, Instant::now()));
    }

    /// The open frame stops counting.
    pub fn close(&mut self) {
        if let Some((i, t)) = self.open.take() {
            *self.spent.entry(i).or_default() += t.elapsed().as_secs_f64();
        }
    }

    /// Seconds frame `index` has been open in this session, up to now.
    pub fn seconds(&self, index: usize) -> f64 {
        let running = match self.open {
            Some((i, t)) if i == index => t.elapsed().as_secs_f64(),
            _ => 0.0,
        };
        self.spent.get(&index).copied().unwrap_or(0.0) + running
    }

    /// Frame `index` counts from zero again (its time was recorded).
    pub fn reset(&mut self, index: usize) {
        self.spent.remove(&index);
        if let Some((i, t)) = self.open.as_mut()
            && *i == index
        {
            *t = Instant::now();
        }
    }
}
