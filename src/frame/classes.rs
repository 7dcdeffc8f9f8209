//! The one class list of the program (`assets/classes.json`): NYUv2's 894 names map to its 40
//! classes (classMapping40), and those to the working class set of the method: 32 classes plus
//! the generalised "other structure", "other furniture" and "other prop". Also the scene types
//! (the 9 most frequent NYUv2 scene types plus "other", after sceneMapping10) and the eight
//! colour names of the paper.
//!
//! The merges of 40 classes into working classes, with the reason for each:
//! - desk -> table: both are horizontal working surfaces on legs; they support the same props.
//! - dresser -> cabinet: both are closed storage furniture standing on the floor.
//! - night stand keeps its own class (bedrooms depend on it); blinds -> curtain and
//!   shower curtain -> curtain: all three are hanging window or bath textiles supported from
//!   behind or above.
//! - floor mat -> other prop: a thin prop lying on the floor; merging it into floor would
//!   hide a support relation (the mat is supported by the floor).

use std::sync::LazyLock;

use serde::{Deserialize, Serialize};

/// Silberman et al.'s four structure classes (`mapToNYUSuperClass` of classMapping40).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StructureClass {
    Floor,
    Structure,
    Furniture,
    Prop,
}

/// One class of the working class set.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct WorkingClass {
    /// 1-based id; 0 means unlabeled in label maps.
    pub id: u16,
    pub name: String,
    pub structure: StructureClass,
    /// The NYUv2 40-class names merged into this class.
    pub from_nyu40: Vec<String>,
}

/// One of NYUv2's 40 classes.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Nyu40Class {
    pub id: u16,
    pub name: String,
    /// Id of the working class it maps to.
    pub working: u16,
}

/// One of NYUv2's 894 classes (the `names` of the labeled .mat).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Nyu894Class {
    pub id: u16,
    pub name: String,
    pub nyu40: u16,
}

/// A NYUv2 scene type name and the scene type of the program it maps to.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct NyuSceneType {
    pub name: String,
    /// Index into [`ClassList::scene_types`].
    pub scene_type: usize,
}

/// The program's class list, as stored in `assets/classes.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClassList {
    pub format: String,
    pub version: u32,
    pub working: Vec<WorkingClass>,
    pub nyu40: Vec<Nyu40Class>,
    /// Empty when the list was built without classMapping40.mat.
    pub nyu894: Vec<Nyu894Class>,
    pub scene_types: Vec<String>,
    pub nyu_scene_types: Vec<NyuSceneType>,
    pub colours: Vec<String>,
}

/// The format name in `classes.json`.
pub const CLASS_LIST_FORMAT: &str = "support-graph/classes";
/// The version of the class list; frames and models record it.
pub const CLASS_LIST_VERSION: u32 = 1;

/// NYUv2's 40 classes in order (classMapping40 `className`), with Silberman's structure class
/// and the working class each maps to.
pub const NYU40: [(&str, StructureClass, &str); 40] = {
    use StructureClass::{Floor as Fl, Furniture as Fu, Prop as P, Structure as S};
    [
        ("wall", S, "wall"),
        ("floor", Fl, "floor"),
        ("cabinet", Fu, "cabinet"),
        ("bed", Fu, "bed"),
        ("chair", Fu, "chair"),
        ("sofa", Fu, "sofa"),
        ("table", Fu, "table"),
        ("door", S, "door"),
        ("window", S, "window"),
        ("bookshelf", Fu, "bookshelf"),
        ("picture", P, "picture"),
        ("counter", S, "counter"),
        ("blinds", S, "curtain"),
        ("desk", Fu, "table"),
        ("shelves", Fu, "shelves"),
        ("curtain", S, "curtain"),
        ("dresser", Fu, "cabinet"),
        ("pillow", P, "pillow"),
        ("mirror", P, "mirror"),
        ("floor mat", P, "other prop"),
        ("clothes", P, "clothes"),
        ("ceiling", S, "ceiling"),
        ("books", P, "books"),
        ("refridgerator", Fu, "refrigerator"),
        ("television", P, "television"),
        ("paper", P, "paper"),
        ("towel", P, "towel"),
        ("shower curtain", S, "curtain"),
        ("box", P, "box"),
        ("whiteboard", S, "whiteboard"),
        ("person", P, "person"),
        ("night stand", Fu, "night stand"),
        ("toilet", Fu, "toilet"),
        ("sink", P, "sink"),
        ("lamp", P, "lamp"),
        ("bathtub", Fu, "bathtub"),
        ("bag", P, "bag"),
        ("otherstructure", S, "other structure"),
        ("otherfurniture", Fu, "other furniture"),
        ("otherprop", P, "other prop"),
    ]
};

/// The working class set in id order (1-based), with its structure class.
pub const WORKING: [(&str, StructureClass); 35] = {
    use StructureClass::{Floor as Fl, Furniture as Fu, Prop as P, Structure as S};
    [
        ("wall", S),
        ("floor", Fl),
        ("cabinet", Fu),
        ("bed", Fu),
        ("chair", Fu),
        ("sofa", Fu),
        ("table", Fu),
        ("door", S),
        ("window", S),
        ("bookshelf", Fu),
        ("picture", P),
        ("counter", S),
        ("curtain", S),
        ("shelves", Fu),
        ("pillow", P),
        ("mirror", P),
        ("clothes", P),
        ("ceiling", S),
        ("books", P),
        ("refrigerator", Fu),
        ("television", P),
        ("paper", P),
        ("towel", P),
        ("box", P),
        ("whiteboard", S),
        ("person", P),
        ("night stand", Fu),
        ("toilet", Fu),
        ("sink", P),
        ("lamp", P),
        ("bathtub", Fu),
        ("bag", P),
        ("other structure", S),
        ("other furniture", Fu),
        ("other prop", P),
    ]
};

/// The program's scene types: the 9 most frequent NYUv2 scene types and "other"
/// (sceneMapping10 `sceneName`).
pub const SCENE_TYPES: [&str; 10] = [
    "bedroom",
    "kitchen",
    "living_room",
    "bathroom",
    "dining_room",
    "office",
    "home_office",
    "classroom",
    "bookstore",
    "other",
];

/// The eight colour attributes of the paper.
pub const COLOURS: [&str; 8] = [
    "red", "green", "blue", "yellow", "brown", "black", "white", "gray",
];

static BUILTIN: LazyLock<ClassList> = LazyLock::new(|| {
    serde_json::from_str(include_str!("../../assets/classes.json"))
        .unwrap_or_else(|_| ClassList::from_tables(Vec::new(), Vec::new()))
});

impl ClassList {
    /// The class list shipped in `assets/classes.json` (compiled in). Should that file not
    /// parse, the code tables without the 894 names stand in (a test guards the asset).
    #[must_use]
    pub fn builtin() -> &'static ClassList {
        &BUILTIN
    }

    /// Builds the list from the code tables, plus NYUv2's 894 names with their 40-class ids
    /// and NYUv2's scene type names with their program scene type, where given.
    #[must_use]
    pub fn from_tables(nyu894: Vec<Nyu894Class>, nyu_scene_types: Vec<NyuSceneType>) -> Self {
        let working = WORKING
            .iter()
            .enumerate()
            .map(|(i, (name, structure))| WorkingClass {
                id: i as u16 + 1,
                name: (*name).to_owned(),
                structure: *structure,
                from_nyu40: NYU40
                    .iter()
                    .filter(|(_, _, w)| w == name)
                    .map(|(n, _, _)| (*n).to_owned())
                    .collect(),
            })
            .collect();
        let nyu40 = NYU40
            .iter()
            .enumerate()
            .map(|(i, (name, _, w))| Nyu40Class {
                id: i as u16 + 1,
                name: (*name).to_owned(),
                working: WORKING
                    .iter()
                    .position(|(n, _)| n == w)
                    .map_or(0, |p| p as u16 + 1),
            })
            .collect();
        let nyu_scene_types = if nyu_scene_types.is_empty() {
            SCENE_TYPES[..9]
                .iter()
                .enumerate()
                .map(|(i, n)| NyuSceneType {
                    name: (*n).to_owned(),
                    scene_type: i,
                })
                .collect()
        } else {
            nyu_scene_types
        };
        Self {
            format: CLASS_LIST_FORMAT.to_owned(),
            version: CLASS_LIST_VERSION,
            working,
            nyu40,
            nyu894,
            scene_types: SCENE_TYPES.iter().map(|s| (*s).to_owned()).collect(),
            nyu_scene_types,
            colours: COLOURS.iter().map(|s| (*s).to_owned()).collect(),
        }
    }

    /// Working class id of a name (exact, case-insensitive), if any.
    #[must_use]
    pub fn working_id(&self, name: &str) -> Option<u16> {
        self.working
            .iter()
            .find(|c| c.name.eq_ignore_ascii_case(name))
            .map(|c| c.id)
    }

    /// Name of a working class id (0 = "unlabeled").
    #[must_use]
    pub fn working_name(&self, id: u16) -> &str {
        if id == 0 {
            return "unlabeled";
        }
        self.working
            .get(usize::from(id) - 1)
            .map_or("unknown", |c| c.name.as_str())
    }

    /// Working class of a NYUv2 40-class id (0 stays 0, unknown ids give `None`).
    #[must_use]
    pub fn working_of_nyu40(&self, id: u16) -> Option<u16> {
        if id == 0 {
            return Some(0);
        }
        self.nyu40.get(usize::from(id) - 1).map(|c| c.working)
    }

    /// Working class of a NYUv2 894-class id (0 stays 0; unknown ids give `None`).
    #[must_use]
    pub fn working_of_nyu894(&self, id: u16) -> Option<u16> {
        if id == 0 {
            return Some(0);
        }
        let c = self.nyu894.get(usize::from(id) - 1)?;
        self.working_of_nyu40(c.nyu40)
    }

    /// Program scene type of a NYUv2 scene type name; unknown names are "other".
    #[must_use]
    pub fn scene_type_of_nyu(&self, name: &str) -> usize {
        if let Some(s) = self.nyu_scene_types.iter().find(|s| s.name == name) {
            return s.scene_type;
        }
        self.scene_types
            .iter()
            .position(|s| s == name)
            .unwrap_or(self.scene_types.len().saturating_sub(1))
    }

    /// Index of a scene type name of the program.
    #[must_use]
    pub fn scene_type_index(&self, name: &str) -> Option<usize> {
        self.scene_types.iter().position(|s| s == name)
    }

    /// Structure class of a working class id (unlabeled counts as prop).
    #[must_use]
    pub fn structure_of(&self, id: u16) -> StructureClass {
        if id == 0 {
            return StructureClass::Prop;
        }
        self.working
            .get(usize::from(id) - 1)
            .map_or(StructureClass::Prop, |c| c.structure)
    }
}
