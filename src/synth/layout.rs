//! Room layouts: the structure (floor, four walls, ceiling), furniture on the floor, things
//! hung on walls, and props on furniture and on each other, drawn from per-scene-type tables.
//!
//! Room coordinates: y up with the floor at y = 0, x and z along the walls; the room spans
//! [0, size.x] x [0, size.y] x [0, size.z]. Every object is a union of axis-aligned boxes
//! ("parts"); the tops of some parts are surfaces that props rest on.

use super::rng::Rng;

/// An axis-aligned box.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Aabb {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

impl Aabb {
    #[must_use]
    pub fn new(min: [f64; 3], max: [f64; 3]) -> Self {
        Self { min, max }
    }

    /// Whether the two boxes overlap by more than `gap` on every axis.
    #[must_use]
    pub fn overlaps(&self, o: &Aabb, gap: f64) -> bool {
        (0..3).all(|a| self.min[a] < o.max[a] + gap && o.min[a] < self.max[a] + gap)
    }

    #[must_use]
    pub fn union(&self, o: &Aabb) -> Aabb {
        let mut u = *self;
        for a in 0..3 {
            u.min[a] = u.min[a].min(o.min[a]);
            u.max[a] = u.max[a].max(o.max[a]);
        }
        u
    }

    #[must_use]
    pub fn contains(&self, p: [f64; 3], margin: f64) -> bool {
        (0..3).all(|a| p[a] >= self.min[a] - margin && p[a] <= self.max[a] + margin)
    }
}

pub use crate::frame::support::SupportType;

/// The kind of a structure element.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Structure {
    Floor,
    /// Wall k: 0 at x = 0, 1 at x = size.x, 2 at z = 0, 3 at z = size.z.
    Wall(usize),
    Ceiling,
}

/// One object of the room.
#[derive(Clone, Debug)]
pub struct RoomObject {
    /// Working class name.
    pub class: &'static str,
    /// Index into the colour names.
    pub colour: usize,
    /// Linear RGB albedo in [0, 1].
    pub albedo: [f64; 3],
    pub parts: Vec<Aabb>,
    pub bounds: Aabb,
    /// Index of the supporting object (`None` for the floor itself).
    pub supporter: Option<usize>,
    pub support_type: SupportType,
    /// Surfaces props can rest on: (part index, free height above it).
    pub surfaces: Vec<(usize, f64)>,
    pub structure: Option<Structure>,
    /// For things hung on a wall: that wall.
    pub wall: Option<usize>,
}

/// A room: its size and objects. Objects 0..6 are floor, walls 0-3 and ceiling.
#[derive(Clone, Debug)]
pub struct Room {
    pub size: [f64; 3],
    pub objects: Vec<RoomObject>,
}

/// The generator's style: which class statistics, colours and placements rooms are drawn
/// from. [`Style::Default`] is the style every shipped model and asset was made with (and
/// stays byte for byte what it was); [`Style::B`] is another "dataset" for the annotation
/// loop's experiment: flatter class presence per scene type (every row's probability p
/// becomes 0.5 + 0.15 p), the other support type taken far more often (pictures and
/// mirrors mostly standing, televisions, towels, bags mostly hung: [`OTHER_WAY_B`]), props
/// also on seats, beds and boxes, half the wall furniture standing free and the free
/// furniture against walls, and other colours (coloured walls, white and black furniture:
/// [`colour_choices`]).
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "lowercase")]
pub enum Style {
    #[default]
    Default,
    B,
}

impl Style {
    /// The style named in a dataset spec (`default`, `b`), any case.
    #[must_use]
    pub fn parse(name: &str) -> Option<Self> {
        match name.to_ascii_lowercase().as_str() {
            "default" | "a" => Some(Style::Default),
            "b" => Some(Style::B),
            _ => None,
        }
    }
}

/// Where a class goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Placement {
    /// On the floor with its back to a wall.
    FloorWall,
    /// On the floor, anywhere.
    FloorFree,
    /// Hung on a wall (support from behind).
    Wall,
    /// On a surface of one of these classes (support from below).
    On(&'static [&'static str]),
}

/// One row of a scene type's table: the class, the probability that a room of this type
/// contains it (the generator's P(class | scene)), how many, and where.
#[derive(Clone, Copy, Debug)]
pub struct ClassRow {
    pub class: &'static str,
    pub probability: f64,
    pub count: (usize, usize),
    placement: Placement,
}

const fn row(
    class: &'static str,
    probability: f64,
    count: (usize, usize),
    placement: Placement,
) -> ClassRow {
    ClassRow {
        class,
        probability,
        count,
        placement,
    }
}

use Placement::{FloorFree as FF, FloorWall as FW, On, Wall as WL};

/// Classes that real rooms hold both ways (books on a shelf and books on a wall rack, a
/// picture hung on a wall and one standing on a dresser, a lamp on a table and one fixed to a
/// wall, a towel on a counter and one on a rail, a bag on the floor and one on a hook): each
/// object of the class takes the other placement with this probability. The rates follow the
/// share of the other support type in COCA's real NYUv2 support lists (bedrooms, Sadeghipour
/// et al.; `tests/learn.rs` compares them), so that the support type is not fixed by the class.
const OTHER_WAY: &[(&str, f64, Placement)] = &[
    // COCA: 510 pictures, 60% from behind.
    (
        "picture",
        0.4,
        On(&["cabinet", "night stand", "table", "counter", "shelves"]),
    ),
    // 37 mirrors, 62% from behind.
    ("mirror", 0.38, On(&["cabinet", "counter", "table"])),
    // 42 televisions, 12% from behind.
    ("television", 0.12, WL),
    // 207 lamps, 1% from behind.
    ("lamp", 0.02, WL),
    // 21 towels, 29% from behind.
    ("towel", 0.29, WL),
    // 257 books, none from behind.
    ("books", 0.02, WL),
    // 86 bags, 27% from behind.
    ("bag", 0.27, WL),
    // 136 clothes, 4% from behind.
    ("clothes", 0.04, WL),
    // 1474 other props, 9% from behind.
    ("other prop", 0.09, WL),
];

/// [`OTHER_WAY`] of [`Style::B`]: the other support type far more often.
const OTHER_WAY_B: &[(&str, f64, Placement)] = &[
    (
        "picture",
        0.75,
        On(&["cabinet", "night stand", "table", "counter", "shelves"]),
    ),
    ("mirror", 0.7, On(&["cabinet", "counter", "table"])),
    ("television", 0.6, WL),
    ("lamp", 0.3, WL),
    ("towel", 0.7, WL),
    ("books", 0.25, WL),
    ("bag", 0.6, WL),
    ("clothes", 0.35, WL),
    ("other prop", 0.3, WL),
];

/// Surfaces props of [`Style::B`] may also rest on, besides their row's.
const B_EXTRA_SURFACES: &[&str] = &["chair", "sofa", "bed", "box", "table", "other furniture"];

/// The placement of one object of row `r`: its row's, or with [`OTHER_WAY`]'s probability
/// the other one (the style's table); [`Style::B`] also swaps furniture against a wall and
/// free-standing furniture half the time.
fn placement_of(r: &ClassRow, style: Style, rng: &mut Rng) -> Placement {
    let table = match style {
        Style::Default => OTHER_WAY,
        Style::B => OTHER_WAY_B,
    };
    let p = match table.iter().find(|x| x.0 == r.class) {
        Some(&(_, p, other)) if rng.chance(p) => other,
        _ => r.placement,
    };
    match (style, p) {
        (Style::B, Placement::FloorWall) if rng.chance(0.5) => Placement::FloorFree,
        (Style::B, Placement::FloorFree) if rng.chance(0.5) => Placement::FloorWall,
        _ => p,
    }
}

const TOPS: &[&str] = &[
    "table",
    "cabinet",
    "counter",
    "night stand",
    "shelves",
    "bookshelf",
    "other furniture",
];

/// The generator's class statistics per scene type (program scene type order).
pub const SCENE_TABLES: [&[ClassRow]; 10] = [
    // bedroom
    &[
        row("bed", 0.95, (1, 1), FW),
        row("night stand", 0.8, (1, 2), FW),
        row("pillow", 0.9, (1, 4), On(&["bed"])),
        row("lamp", 0.6, (1, 2), On(&["night stand", "cabinet"])),
        row("cabinet", 0.6, (1, 2), FW),
        row("picture", 0.7, (1, 3), WL),
        row("window", 0.6, (1, 2), WL),
        row("curtain", 0.5, (1, 2), WL),
        row("door", 0.5, (1, 1), WL),
        row("clothes", 0.4, (1, 3), On(&["bed", "chair", "cabinet"])),
        row(
            "books",
            0.4,
            (1, 4),
            On(&["night stand", "cabinet", "books", "shelves"]),
        ),
        row("mirror", 0.3, (1, 1), WL),
        row("television", 0.2, (1, 1), On(&["cabinet"])),
        row("box", 0.3, (1, 2), FF),
        row("bag", 0.3, (1, 2), FF),
        row("other prop", 0.6, (1, 4), On(TOPS)),
        row("chair", 0.3, (1, 1), FF),
        row("shelves", 0.2, (1, 1), FW),
    ],
    // kitchen
    &[
        row("counter", 0.95, (1, 3), FW),
        row("cabinet", 0.9, (1, 3), FW),
        row("refrigerator", 0.8, (1, 1), FW),
        row("sink", 0.8, (1, 1), On(&["counter"])),
        row(
            "other prop",
            0.95,
            (2, 8),
            On(&["counter", "table", "cabinet", "other prop", "box"]),
        ),
        row("table", 0.5, (1, 1), FF),
        row("chair", 0.5, (1, 4), FF),
        row("window", 0.6, (1, 2), WL),
        row(
            "box",
            0.3,
            (1, 2),
            On(&["counter", "refrigerator", "cabinet"]),
        ),
        row("paper", 0.3, (1, 2), On(&["counter", "table"])),
        row("towel", 0.3, (1, 1), On(&["counter"])),
        row("door", 0.4, (1, 1), WL),
        row("picture", 0.3, (1, 1), WL),
        row("bag", 0.2, (1, 1), FF),
    ],
    // living_room
    &[
        row("sofa", 0.95, (1, 2), FW),
        row("table", 0.9, (1, 2), FF),
        row("chair", 0.5, (1, 2), FF),
        row("cabinet", 0.6, (1, 2), FW),
        row("television", 0.7, (1, 1), On(&["cabinet", "table"])),
        row("pillow", 0.8, (1, 4), On(&["sofa"])),
        row("picture", 0.8, (1, 3), WL),
        row("lamp", 0.6, (1, 2), On(&["table", "cabinet"])),
        row("window", 0.7, (1, 2), WL),
        row("curtain", 0.6, (1, 2), WL),
        row(
            "books",
            0.5,
            (1, 4),
            On(&["table", "shelves", "bookshelf", "books"]),
        ),
        row("other prop", 0.8, (1, 5), On(TOPS)),
        row("shelves", 0.4, (1, 1), FW),
        row("bookshelf", 0.3, (1, 1), FW),
        row("box", 0.2, (1, 1), FF),
        row("door", 0.4, (1, 1), WL),
        row("other furniture", 0.3, (1, 1), FF),
    ],
    // bathroom
    &[
        row("toilet", 0.9, (1, 1), FW),
        row("counter", 0.9, (1, 1), FW),
        row("sink", 0.9, (1, 1), On(&["counter"])),
        row("bathtub", 0.6, (1, 1), FW),
        row("towel", 0.8, (1, 3), On(&["counter", "bathtub", "toilet"])),
        row("mirror", 0.8, (1, 1), WL),
        row("cabinet", 0.5, (1, 1), FW),
        row(
            "other prop",
            0.8,
            (1, 5),
            On(&["counter", "toilet", "cabinet", "shelves"]),
        ),
        row("curtain", 0.5, (1, 1), WL),
        row("door", 0.5, (1, 1), WL),
        row("shelves", 0.3, (1, 1), FW),
        row("box", 0.2, (1, 1), FF),
    ],
    // dining_room
    &[
        row("table", 0.95, (1, 1), FF),
        row("chair", 0.95, (2, 6), FF),
        row(
            "other prop",
            0.8,
            (1, 6),
            On(&["table", "cabinet", "other prop"]),
        ),
        row("picture", 0.7, (1, 3), WL),
        row("window", 0.6, (1, 2), WL),
        row("curtain", 0.4, (1, 2), WL),
        row("cabinet", 0.5, (1, 2), FW),
        row("lamp", 0.4, (1, 1), On(&["cabinet", "table"])),
        row("door", 0.3, (1, 1), WL),
        row("bookshelf", 0.2, (1, 1), FW),
    ],
    // office
    &[
        row("table", 0.95, (1, 3), FW),
        row("chair", 0.9, (1, 3), FF),
        row("television", 0.85, (1, 3), On(&["table"])),
        row("paper", 0.7, (1, 4), On(&["table", "paper", "cabinet"])),
        row(
            "books",
            0.6,
            (1, 5),
            On(&["table", "shelves", "bookshelf", "books"]),
        ),
        row("box", 0.5, (1, 3), FF),
        row("cabinet", 0.6, (1, 2), FW),
        row("shelves", 0.4, (1, 1), FW),
        row("bookshelf", 0.4, (1, 1), FW),
        row("whiteboard", 0.4, (1, 1), WL),
        row(
            "other prop",
            0.8,
            (1, 6),
            On(&["table", "cabinet", "shelves"]),
        ),
        row("lamp", 0.3, (1, 1), On(&["table"])),
        row("window", 0.5, (1, 2), WL),
        row("bag", 0.3, (1, 1), FF),
        row("door", 0.3, (1, 1), WL),
        row("picture", 0.3, (1, 1), WL),
    ],
    // home_office
    &[
        row("table", 0.9, (1, 2), FW),
        row("chair", 0.8, (1, 2), FF),
        row("television", 0.7, (1, 2), On(&["table"])),
        row(
            "books",
            0.7,
            (2, 8),
            On(&["table", "shelves", "bookshelf", "books"]),
        ),
        row("bookshelf", 0.5, (1, 2), FW),
        row("shelves", 0.4, (1, 1), FW),
        row("lamp", 0.5, (1, 1), On(&["table", "shelves"])),
        row("paper", 0.6, (1, 3), On(&["table"])),
        row("box", 0.4, (1, 2), FF),
        row("cabinet", 0.5, (1, 1), FW),
        row("picture", 0.5, (1, 2), WL),
        row("window", 0.5, (1, 1), WL),
        row("other prop", 0.8, (1, 5), On(TOPS)),
        row("sofa", 0.2, (1, 1), FW),
    ],
    // classroom
    &[
        row("table", 0.95, (3, 6), FF),
        row("chair", 0.95, (3, 8), FF),
        row("whiteboard", 0.8, (1, 1), WL),
        row("paper", 0.6, (1, 5), On(&["table"])),
        row("books", 0.5, (1, 5), On(&["table", "books"])),
        row("bag", 0.5, (1, 3), FF),
        row("window", 0.6, (1, 3), WL),
        row("door", 0.4, (1, 1), WL),
        row("cabinet", 0.3, (1, 1), FW),
        row("other prop", 0.6, (1, 4), On(&["table", "cabinet"])),
    ],
    // bookstore
    &[
        row("bookshelf", 0.95, (2, 5), FW),
        row(
            "books",
            0.95,
            (10, 30),
            On(&["bookshelf", "shelves", "table", "books"]),
        ),
        row("table", 0.5, (1, 2), FF),
        row("shelves", 0.5, (1, 2), FW),
        row("box", 0.4, (1, 2), FF),
        row("other prop", 0.5, (1, 3), On(&["table", "shelves"])),
        row("chair", 0.2, (1, 1), FF),
        row("counter", 0.3, (1, 1), FW),
        row("picture", 0.2, (1, 1), WL),
    ],
    // other
    &[
        row("table", 0.5, (1, 2), FF),
        row("chair", 0.5, (1, 3), FF),
        row("cabinet", 0.5, (1, 2), FW),
        row("shelves", 0.3, (1, 1), FW),
        row("box", 0.6, (1, 4), FF),
        row("other furniture", 0.6, (1, 3), FF),
        row("other prop", 0.8, (1, 6), On(TOPS)),
        row("picture", 0.4, (1, 2), WL),
        row("window", 0.4, (1, 2), WL),
        row("door", 0.4, (1, 1), WL),
        row("bag", 0.3, (1, 2), FF),
        row("sofa", 0.2, (1, 1), FW),
        row("lamp", 0.3, (1, 1), On(&["table", "cabinet"])),
        row("other structure", 0.3, (1, 1), FW),
    ],
];

/// RGB of the eight colour names (linear, 0..1), in the class list's order.
pub const COLOUR_RGB: [[f64; 3]; 8] = [
    [0.62, 0.07, 0.06],    // red
    [0.08, 0.38, 0.10],    // green
    [0.06, 0.13, 0.55],    // blue
    [0.80, 0.62, 0.08],    // yellow
    [0.30, 0.15, 0.06],    // brown
    [0.025, 0.025, 0.028], // black
    [0.78, 0.78, 0.74],    // white
    [0.28, 0.28, 0.28],    // gray
];

/// Colours a class is usually seen in (indices into [`COLOUR_RGB`]), in a style.
fn colour_choices(class: &str, style: Style) -> &'static [usize] {
    if style == Style::B {
        return match class {
            "wall" | "ceiling" => &[3, 1, 2, 0, 6],
            "floor" => &[6, 7, 0, 5],
            "bed" | "sofa" | "pillow" | "clothes" | "towel" | "bag" | "curtain" => {
                &[6, 6, 5, 5, 7, 0]
            }
            "table" | "chair" | "cabinet" | "night stand" | "bookshelf" | "shelves" | "door" => {
                &[6, 5, 5, 7, 0, 1]
            }
            "counter" => &[5, 0, 2],
            "refrigerator" | "toilet" | "sink" | "bathtub" => &[5, 7, 6],
            "television" => &[6, 7],
            "window" | "mirror" => &[7, 5],
            "whiteboard" | "paper" => &[6, 3],
            _ => &[3, 1, 2, 0, 6, 5],
        };
    }
    match class {
        "wall" | "ceiling" => &[6, 6, 6, 6, 7, 7, 3],
        "floor" => &[4, 7, 4, 6, 5],
        "bed" | "sofa" | "pillow" | "clothes" | "towel" | "bag" | "curtain" => {
            &[0, 1, 2, 3, 4, 5, 6, 7]
        }
        "table" | "chair" | "cabinet" | "night stand" | "bookshelf" | "shelves" | "door" => {
            &[4, 4, 6, 5, 7]
        }
        "counter" => &[6, 7, 4, 5],
        "refrigerator" | "toilet" | "sink" | "bathtub" => &[6, 6, 7],
        "television" => &[5, 5, 7],
        "window" | "mirror" => &[6, 2, 7],
        "whiteboard" | "paper" => &[6],
        _ => &[0, 1, 2, 3, 4, 5, 6, 7],
    }
}

/// Furniture dimensions: (along the wall, depth, height) ranges in metres.
fn furniture_size(class: &str, rng: &mut Rng) -> [f64; 3] {
    let (w, d, h) = match class {
        "bed" => ((0.9, 1.8), (1.9, 2.1), (0.4, 0.6)),
        "night stand" => ((0.4, 0.6), (0.35, 0.5), (0.5, 0.7)),
        "cabinet" => ((0.6, 1.6), (0.4, 0.6), (0.7, 1.9)),
        "counter" => ((1.2, 3.0), (0.55, 0.65), (0.86, 0.94)),
        "refrigerator" => ((0.7, 0.9), (0.65, 0.75), (1.7, 1.9)),
        "table" => ((0.8, 1.8), (0.6, 1.0), (0.45, 0.78)),
        "chair" => ((0.42, 0.5), (0.42, 0.5), (0.85, 1.0)),
        "sofa" => ((1.6, 2.4), (0.8, 1.0), (0.75, 0.9)),
        "bookshelf" => ((0.8, 1.2), (0.3, 0.4), (1.5, 2.1)),
        "shelves" => ((0.8, 1.5), (0.28, 0.35), (0.8, 1.2)),
        "toilet" => ((0.38, 0.45), (0.6, 0.7), (0.7, 0.8)),
        "bathtub" => ((1.5, 1.7), (0.7, 0.8), (0.5, 0.6)),
        "box" => ((0.25, 0.5), (0.25, 0.5), (0.2, 0.45)),
        "bag" => ((0.3, 0.45), (0.15, 0.25), (0.3, 0.45)),
        "other structure" => ((0.3, 0.6), (0.3, 0.6), (1.0, 2.0)),
        _ => ((0.5, 1.2), (0.4, 0.8), (0.4, 1.2)),
    };
    [
        rng.range(w.0, w.1),
        rng.range(d.0, d.1),
        rng.range(h.0, h.1),
    ]
}

/// Prop dimensions (x, z, height) ranges in metres.
fn prop_size(class: &str, rng: &mut Rng) -> [f64; 3] {
    let (w, d, h) = match class {
        "books" => ((0.15, 0.25), (0.2, 0.3), (0.03, 0.2)),
        "pillow" => ((0.4, 0.6), (0.3, 0.45), (0.1, 0.18)),
        "lamp" => ((0.18, 0.35), (0.18, 0.35), (0.3, 0.6)),
        "paper" => ((0.21, 0.3), (0.21, 0.3), (0.005, 0.03)),
        "box" => ((0.15, 0.4), (0.15, 0.4), (0.1, 0.3)),
        "towel" => ((0.25, 0.45), (0.2, 0.3), (0.04, 0.1)),
        "clothes" => ((0.3, 0.6), (0.3, 0.5), (0.05, 0.15)),
        "television" => ((0.4, 0.9), (0.06, 0.2), (0.3, 0.6)),
        "sink" => ((0.45, 0.6), (0.38, 0.48), (0.12, 0.22)),
        // Standing on a surface, upright.
        "picture" => ((0.2, 0.45), (0.02, 0.05), (0.2, 0.45)),
        "mirror" => ((0.3, 0.5), (0.02, 0.04), (0.4, 0.6)),
        _ => ((0.06, 0.3), (0.06, 0.3), (0.05, 0.35)),
    };
    [
        rng.range(w.0, w.1),
        rng.range(d.0, d.1),
        rng.range(h.0, h.1),
    ]
}

/// Wall item sizes: (width along the wall, height, thickness) and bottom height ranges.
fn wall_item(class: &str, rng: &mut Rng, ceiling: f64) -> ([f64; 3], f64) {
    let ((w0, w1), (h0, h1), t, (b0, b1)) = match class {
        "picture" => ((0.3, 1.0), (0.3, 0.8), 0.03, (1.1, 1.6)),
        "window" => ((0.8, 1.6), (1.0, 1.4), 0.04, (0.8, 1.0)),
        "whiteboard" => ((1.2, 2.4), (0.9, 1.2), 0.03, (0.8, 0.95)),
        "mirror" => ((0.4, 0.8), (0.6, 1.1), 0.02, (1.0, 1.3)),
        "curtain" => ((0.6, 1.5), (1.8, 2.2), 0.06, (0.05, 0.3)),
        "door" => ((0.8, 0.95), (2.0, 2.1), 0.04, (0.0, 0.0)),
        "television" => ((0.8, 1.3), (0.5, 0.8), 0.06, (1.0, 1.4)),
        // Props held from behind: a wall lamp, a towel on a rail, books on a wall rack, a
        // bag or clothes on a hook, a clock.
        "lamp" => ((0.15, 0.3), (0.2, 0.35), 0.15, (1.5, 1.9)),
        "towel" => ((0.3, 0.6), (0.4, 0.7), 0.04, (0.8, 1.2)),
        "books" => ((0.15, 0.4), (0.15, 0.3), 0.2, (1.2, 1.6)),
        "bag" => ((0.3, 0.45), (0.3, 0.45), 0.12, (1.0, 1.5)),
        "clothes" => ((0.4, 0.6), (0.6, 1.0), 0.1, (0.6, 1.2)),
        "other prop" => ((0.2, 0.4), (0.2, 0.4), 0.05, (1.3, 1.9)),
        _ => ((0.6, 1.2), (0.6, 0.8), 0.35, (1.45, 1.55)),
    };
    let h = rng.range(h0, h1).min(ceiling - 0.1);
    let bottom = rng.range(b0, b1).min(ceiling - h - 0.05).max(0.0);
    ([rng.range(w0, w1), h, t], bottom)
}

fn albedo_of(colour: usize, rng: &mut Rng) -> [f64; 3] {
    let base = COLOUR_RGB[colour];
    let s = rng.range(0.85, 1.15);
    [
        (base[0] * s).clamp(0.0, 1.0),
        (base[1] * s).clamp(0.0, 1.0),
        (base[2] * s).clamp(0.0, 1.0),
    ]
}

/// The parts of a piece of furniture occupying `b`, and which parts are surfaces (with the
/// free height above each). `toward` is the axis and sign of the front (away from the wall).
fn furniture_parts(
    class: &str,
    b: Aabb,
    back_axis: usize,
    back_at_min: bool,
    rng: &mut Rng,
) -> (Vec<Aabb>, Vec<(usize, f64)>) {
    let [x0, y0, z0] = b.min;
    let [x1, y1, z1] = b.max;
    let slab = |y_lo: f64, y_hi: f64| Aabb::new([x0, y_lo, z0], [x1, y_hi, z1]);
    // A thin slice of the box at its back, `t` thick.
    let back = |t: f64, y_lo: f64, y_hi: f64| {
        let mut p = Aabb::new([x0, y_lo, z0], [x1, y_hi, z1]);
        if back_at_min {
            p.max[back_axis] = p.min[back_axis] + t;
        } else {
            p.min[back_axis] = p.max[back_axis] - t;
        }
        p
    };
    match class {
        "table" => {
            let t = 0.04;
            let leg = 0.05;
            let mut parts = vec![slab(y1 - t, y1)];
            for (lx, lz) in [
                (x0, z0),
                (x1 - leg, z0),
                (x0, z1 - leg),
                (x1 - leg, z1 - leg),
            ] {
                parts.push(Aabb::new([lx, y0, lz], [lx + leg, y1 - t, lz + leg]));
            }
            (parts, vec![(0, 2.0)])
        }
        "chair" => {
            let seat = 0.45;
            let leg = 0.04;
            let mut parts = vec![slab(seat - 0.05, seat)];
            for (lx, lz) in [
                (x0, z0),
                (x1 - leg, z0),
                (x0, z1 - leg),
                (x1 - leg, z1 - leg),
            ] {
                parts.push(Aabb::new([lx, y0, lz], [lx + leg, seat - 0.05, lz + leg]));
            }
            parts.push(back(0.05, seat, y1));
            (parts, vec![(0, 0.3)])
        }
        "bed" => {
            let parts = vec![slab(y0, y1), back(0.08, y1, y1 + rng.range(0.4, 0.7))];
            (parts, vec![(0, 1.0)])
        }
        "sofa" => {
            let seat = 0.42;
            let parts = vec![slab(y0, seat), back(0.2, seat, y1)];
            (parts, vec![(0, 0.4)])
        }
        "bookshelf" | "shelves" => {
            let t = 0.025;
            let boards = if class == "bookshelf" {
                rng.int(4, 6)
            } else {
                rng.int(2, 3)
            };
            let mut parts = vec![back(0.02, y0, y1)];
            let side_axis = 2 - back_axis; // 0 <-> 2
            let side = |at_min: bool| {
                let mut p = Aabb::new([x0, y0, z0], [x1, y1, z1]);
                if at_min {
                    p.max[side_axis] = p.min[side_axis] + t;
                } else {
                    p.min[side_axis] = p.max[side_axis] - t;
                }
                p
            };
            parts.push(side(true));
            parts.push(side(false));
            let mut surfaces = Vec::new();
            let step = (y1 - y0) / boards as f64;
            for k in 0..=boards {
                let y = y0 + k as f64 * step;
                let (lo, hi) = if k == boards {
                    (y1 - t, y1)
                } else {
                    (y, y + t)
                };
                parts.push(Aabb::new([x0, lo, z0], [x1, hi, z1]));
                let clearance = if k == boards { 0.6 } else { step - t - 0.01 };
                surfaces.push((parts.len() - 1, clearance));
            }
            (parts, surfaces)
        }
        "toilet" => {
            let parts = vec![slab(y0, 0.42), back(0.18, 0.42, y1)];
            (parts, vec![(1, 0.3)])
        }
        _ => (vec![b], vec![(0, 1.5)]),
    }
}

/// Builds a room of scene type `scene` (program index) in the default style. `clutter`
/// scales object counts.
#[must_use]
pub fn build_room(scene: usize, clutter: f64, rng: &mut Rng) -> Room {
    build_room_styled(scene, clutter, Style::Default, rng)
}

/// [`build_room`] in a [`Style`].
#[must_use]
pub fn build_room_styled(scene: usize, clutter: f64, style: Style, rng: &mut Rng) -> Room {
    let size = [
        rng.range(3.0, 5.5),
        rng.range(2.5, 3.0),
        rng.range(3.0, 5.5),
    ];
    let mut objects = Vec::new();
    let structure = |class: &'static str,
                     colour: usize,
                     parts: Vec<Aabb>,
                     s: Structure,
                     sup: Option<usize>,
                     st: SupportType,
                     rng: &mut Rng| RoomObject {
        class,
        colour,
        albedo: albedo_of(colour, rng),
        bounds: parts[0],
        parts,
        supporter: sup,
        support_type: st,
        surfaces: Vec::new(),
        structure: Some(s),
        wall: None,
    };
    let pick_colour =
        |class: &str, rng: &mut Rng| *rng.pick(colour_choices(class, style)).unwrap_or(&7);
    let [sx, sy, sz] = size;
    let c = pick_colour("floor", rng);
    objects.push(structure(
        "floor",
        c,
        vec![Aabb::new([0.0, -0.05, 0.0], [sx, 0.0, sz])],
        Structure::Floor,
        None,
        SupportType::Below,
        rng,
    ));
    let wall_colour = pick_colour("wall", rng);
    let walls = [
        Aabb::new([-0.05, 0.0, 0.0], [0.0, sy, sz]),
        Aabb::new([sx, 0.0, 0.0], [sx + 0.05, sy, sz]),
        Aabb::new([0.0, 0.0, -0.05], [sx, sy, 0.0]),
        Aabb::new([0.0, 0.0, sz], [sx, sy, sz + 0.05]),
    ];
    for (k, w) in walls.iter().enumerate() {
        objects.push(structure(
            "wall",
            wall_colour,
            vec![*w],
            Structure::Wall(k),
            Some(0),
            SupportType::Below,
            rng,
        ));
    }
    let c = pick_colour("ceiling", rng);
    objects.push(structure(
        "ceiling",
        c,
        vec![Aabb::new([0.0, sy, 0.0], [sx, sy + 0.05, sz])],
        Structure::Ceiling,
        Some(1),
        SupportType::Behind,
        rng,
    ));

    let table = SCENE_TABLES[scene.min(9)];
    // Furniture first, then wall items, then props (which need their supporters).
    let mut order: Vec<&ClassRow> = table
        .iter()
        .filter(|r| matches!(r.placement, Placement::FloorWall | Placement::FloorFree))
        .collect();
    order.extend(table.iter().filter(|r| r.placement == Placement::Wall));
    order.extend(
        table
            .iter()
            .filter(|r| matches!(r.placement, Placement::On(_))),
    );
    for r in order {
        let probability = match style {
            Style::Default => r.probability,
            Style::B => 0.5 + 0.15 * r.probability,
        };
        if !rng.chance(probability) {
            continue;
        }
        // NYUv2 frames show 10-40 labelled objects; the tables' counts are scaled up to match
        // what a camera in the room then sees.
        let n = ((rng.int(r.count.0, r.count.1) as f64) * clutter * 1.6)
            .round()
            .max(1.0) as usize;
        for _ in 0..n {
            let placement = placement_of(r, style, rng);
            for _attempt in 0..25 {
                let placed = match placement {
                    Placement::FloorWall | Placement::FloorFree => place_furniture(
                        r.class,
                        placement == Placement::FloorWall,
                        size,
                        &objects,
                        rng,
                    ),
                    Placement::Wall => place_on_wall(r.class, size, &objects, rng),
                    Placement::On(supporters) if style == Style::B => {
                        let mut all = supporters.to_vec();
                        all.extend(B_EXTRA_SURFACES.iter().filter(|c| !supporters.contains(c)));
                        place_prop(r.class, &all, &objects, rng)
                    }
                    Placement::On(supporters) => place_prop(r.class, supporters, &objects, rng),
                };
                if let Some(mut o) = placed {
                    o.colour = pick_colour(r.class, rng);
                    o.albedo = albedo_of(o.colour, rng);
                    objects.push(o);
                    break;
                }
            }
        }
    }
    Room { size, objects }
}

fn collides(b: &Aabb, objects: &[RoomObject], gap: f64) -> bool {
    objects
        .iter()
        .filter(|o| o.structure.is_none())
        .any(|o| o.bounds.overlaps(b, gap) && o.parts.iter().any(|p| p.overlaps(b, gap)))
}

fn new_object(
    class: &'static str,
    parts: Vec<Aabb>,
    surfaces: Vec<(usize, f64)>,
    supporter: usize,
    st: SupportType,
) -> RoomObject {
    let bounds = parts.iter().skip(1).fold(parts[0], |a, p| a.union(p));
    RoomObject {
        class,
        colour: 7,
        albedo: COLOUR_RGB[7],
        parts,
        bounds,
        supporter: Some(supporter),
        support_type: st,
        surfaces,
        structure: None,
        wall: None,
    }
}

fn place_furniture(
    class: &'static str,
    against_wall: bool,
    size: [f64; 3],
    objects: &[RoomObject],
    rng: &mut Rng,
) -> Option<RoomObject> {
    let [w, d, h] = furniture_size(class, rng);
    let wall = rng.int(0, 3);
    // Along-wall axis and the axis away from the wall.
    let (along, away) = if wall < 2 { (2, 0) } else { (0, 2) };
    let mut min = [0.0; 3];
    let mut max = [0.0; 3];
    let (len_along, len_away) = (w, d);
    let room_along = size[along];
    let room_away = size[away];
    if len_along > room_along - 0.1 || len_away > room_away - 0.1 {
        return None;
    }
    let a0 = rng.range(0.02, room_along - len_along - 0.02);
    let b0 = if against_wall {
        if wall.is_multiple_of(2) {
            0.0
        } else {
            room_away - len_away
        }
    } else {
        rng.range(0.4, (room_away - len_away - 0.4).max(0.41))
    };
    min[along] = a0;
    max[along] = a0 + len_along;
    min[away] = b0;
    max[away] = b0 + len_away;
    min[1] = 0.0;
    max[1] = h;
    let b = Aabb::new(min, max);
    if (0..3).any(|a| b.max[a] > size[a] + 1e-9 || b.min[a] < -1e-9) {
        return None;
    }
    let back_at_min = wall.is_multiple_of(2);
    let (parts, surfaces) = furniture_parts(class, b, away, back_at_min, rng);
    let mut o = new_object(class, parts, surfaces, 0, SupportType::Below);
    if o.bounds.max[1] > size[1] - 0.05 || collides(&o.bounds, objects, 0.03) {
        return None;
    }
    o.wall = against_wall.then_some(wall);
    Some(o)
}

fn place_on_wall(
    class: &'static str,
    size: [f64; 3],
    objects: &[RoomObject],
    rng: &mut Rng,
) -> Option<RoomObject> {
    let ([w, h, t], bottom) = wall_item(class, rng, size[1]);
    let wall = rng.int(0, 3);
    let (along, away) = if wall < 2 { (2, 0) } else { (0, 2) };
    if w > size[along] - 0.2 {
        return None;
    }
    let a0 = rng.range(0.05, size[along] - w - 0.05);
    let mut min = [0.0; 3];
    let mut max = [0.0; 3];
    min[along] = a0;
    max[along] = a0 + w;
    min[1] = bottom;
    max[1] = bottom + h;
    if wall.is_multiple_of(2) {
        min[away] = 0.0;
        max[away] = t;
    } else {
        min[away] = size[away] - t;
        max[away] = size[away];
    }
    let b = Aabb::new(min, max);
    // Not in front of furniture or other wall items (doors must reach the floor freely).
    if collides(&b, objects, 0.02) {
        return None;
    }
    let mut o = new_object(class, vec![b], Vec::new(), 1 + wall, SupportType::Behind);
    o.wall = Some(wall);
    Some(o)
}

fn place_prop(
    class: &'static str,
    supporters: &[&str],
    objects: &[RoomObject],
    rng: &mut Rng,
) -> Option<RoomObject> {
    let candidates: Vec<usize> = objects
        .iter()
        .enumerate()
        .filter(|(_, o)| {
            o.structure.is_none() && supporters.contains(&o.class) && !o.surfaces.is_empty()
        })
        .map(|(i, _)| i)
        .collect();
    let &s = rng.pick(&candidates)?;
    let sup = &objects[s];
    let &(part, clearance) = rng.pick(&sup.surfaces)?;
    let top = sup.parts[part];
    let [mut w, mut d, mut h] = prop_size(class, rng);
    // Books on shelves stand upright.
    if class == "books" && matches!(sup.class, "bookshelf" | "shelves") {
        w = rng.range(0.03, 0.25);
        d = rng.range(
            0.15,
            (top.max[2] - top.min[2])
                .min(top.max[0] - top.min[0])
                .clamp(0.16, 0.3),
        );
        h = rng.range(0.15, 0.3);
    }
    h = h.min(clearance - 0.01);
    if h < 0.005 {
        return None;
    }
    // Orient along the surface's longer side, then keep it inside the surface.
    let (sx, sz) = (top.max[0] - top.min[0], top.max[2] - top.min[2]);
    if (sx < sz) != (w < d) {
        std::mem::swap(&mut w, &mut d);
    }
    if w > sx - 0.01 || d > sz - 0.01 {
        return None;
    }
    let x0 = rng.range(top.min[0] + 0.005, top.max[0] - w - 0.005);
    let z0 = rng.range(top.min[2] + 0.005, top.max[2] - d - 0.005);
    let b = Aabb::new([x0, top.max[1], z0], [x0 + w, top.max[1] + h, z0 + d]);
    // Clear of everything but the supporter (touching its surface from above is fine).
    let clear = objects
        .iter()
        .enumerate()
        .filter(|(i, o)| *i != s && o.structure.is_none())
        .all(|(_, o)| !o.parts.iter().any(|p| p.overlaps(&b, 0.005)));
    let own = sup
        .parts
        .iter()
        .enumerate()
        .all(|(k, p)| k == part || !p.overlaps(&b, -0.001));
    if !clear || !own {
        return None;
    }
    let surfaces = if matches!(class, "books" | "box" | "paper" | "other prop") {
        vec![(0, 0.5)]
    } else {
        Vec::new()
    };
    Some(new_object(class, vec![b], surfaces, s, SupportType::Below))
}

/// Adds up to two foreground objects on the floor 1-2.2 m in front of a camera at `camera`
/// looking along `yaw`, each with probability `p`, where they fit.
pub fn add_occluders(
    room: &mut Room,
    camera: [f64; 3],
    yaw: f64,
    p: f64,
    style: Style,
    rng: &mut Rng,
) {
    for _ in 0..2 {
        if !rng.chance(p) {
            continue;
        }
        let class = *rng
            .pick(&["chair", "box", "other furniture"])
            .unwrap_or(&"box");
        for _attempt in 0..10 {
            let t = rng.range(1.0, 2.2);
            let side = rng.range(-0.6, 0.6);
            let (cx, cz) = (
                camera[0] + t * yaw.sin() + side * yaw.cos(),
                camera[2] + t * yaw.cos() - side * yaw.sin(),
            );
            let [w, d, h] = furniture_size(class, rng);
            let b = Aabb::new(
                [cx - w / 2.0, 0.0, cz - d / 2.0],
                [cx + w / 2.0, h, cz + d / 2.0],
            );
            if b.min[0] < 0.05
                || b.min[2] < 0.05
                || b.max[0] > room.size[0] - 0.05
                || b.max[2] > room.size[2] - 0.05
            {
                continue;
            }
            // Clear of the camera (0.5 m) and of everything else.
            let mut around = b;
            for a in [0, 2] {
                around.min[a] -= 0.5;
                around.max[a] += 0.5;
            }
            if around.contains([camera[0], b.min[1], camera[2]], 0.0)
                || collides(&b, &room.objects, 0.03)
            {
                continue;
            }
            let (parts, surfaces) = furniture_parts(class, b, 2, rng.chance(0.5), rng);
            let mut o = new_object(class, parts, surfaces, 0, SupportType::Below);
            o.colour = *rng.pick(colour_choices(class, style)).unwrap_or(&7);
            o.albedo = albedo_of(o.colour, rng);
            room.objects.push(o);
            break;
        }
    }
}
