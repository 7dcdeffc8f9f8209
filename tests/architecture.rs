//! The layers of ARCHITECTURE.md, enforced: every path into the crate (`use crate::...`,
//! `use super::...`, `support_graph::...` and paths written in code) is read from the source
//! with `syn`, resolved to the file that defines the name, and checked:
//!
//! - a module imports only its own layer and the layers below it;
//! - no files import each other in a loop (a cycle of any length, also inside one layer);
//!   a module's own file and its children's files may use each other.
//!
//! Test code (`#[cfg(test)]` items and modules) is left out: tests may use any layer.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use syn::visit::Visit;

/// The layers from the bottom up, as ARCHITECTURE.md lists them. A module may import its own
/// layer and those before it. `lib.rs` (the library's facade) and `main.rs` stand above all.
const LAYERS: &[&[&str]] = &[
    &["util"],
    &["frame"],
    &["synth"],
    &["geometry"],
    &["regions"],
    &["features"],
    &["learn"],
    &["support"],
    &["graph"],
    &["eval"],
    &["pipeline"],
    &["annotate"],
    &["app"],
    &["cli"],
];

fn layer_of(top: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&top))
}

/// Which crate a module tree belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Tree {
    Lib,
    Bin,
}

/// One module: where it is and what it holds.
#[derive(Debug, Default)]
struct Module {
    file: PathBuf,
    /// Items defined here (structs, functions, traits, ...), by name.
    items: BTreeSet<String>,
    /// Child modules, by name, to their index.
    children: BTreeMap<String, usize>,
    /// Names this module hands on (`pub use`), to the absolute path they name.
    reexports: BTreeMap<String, Vec<String>>,
    /// Glob re-exports (`pub use x::*`), as absolute module paths.
    globs: Vec<Vec<String>>,
}

/// A path into the crate written in one module, absolute (without `crate`).
struct Reference {
    from: usize,
    tree: Tree,
    path: Vec<String>,
    /// A `pub use`: a name handed on, checked for its layer but no import of the file's own
    /// code (a path through it is followed to the file that defines the name).
    reexport: bool,
}

#[derive(Default)]
struct Crate {
    modules: Vec<Module>,
    /// Absolute module path (per tree) of each module.
    paths: Vec<(Tree, Vec<String>)>,
    references: Vec<Reference>,
    lib_root: usize,
    bin_root: Option<usize>,
}

fn is_test_only(attrs: &[syn::Attribute]) -> bool {
    attrs.iter().any(|a| {
        a.path().is_ident("cfg")
            && a.parse_args::<syn::Meta>()
                .is_ok_and(|m| m.path().is_ident("test"))
    })
}

/// Collects the leaves of a `use` tree as (visible name, path), `*` for a glob.
fn use_leaves(tree: &syn::UseTree, prefix: &mut Vec<String>, out: &mut Vec<(String, Vec<String>)>) {
    match tree {
        syn::UseTree::Path(p) => {
            prefix.push(p.ident.to_string());
            use_leaves(&p.tree, prefix, out);
            prefix.pop();
        }
        syn::UseTree::Name(n) => {
            let name = n.ident.to_string();
            if name == "self" {
                if let Some(last) = prefix.last() {
                    out.push((last.clone(), prefix.clone()));
                }
            } else {
                let mut p = prefix.clone();
                p.push(name.clone());
                out.push((name, p));
            }
        }
        syn::UseTree::Rename(r) => {
            let mut p = prefix.clone();
            p.push(r.ident.to_string());
            out.push((r.rename.to_string(), p));
        }
        syn::UseTree::Glob(_) => out.push(("*".into(), prefix.clone())),
        syn::UseTree::Group(g) => {
            for t in &g.items {
                use_leaves(t, prefix, out);
            }
        }
    }
}

/// The paths written in a module's code (not in its `use` items), as written.
#[derive(Default)]
struct PathCollector {
    paths: Vec<Vec<String>>,
}

impl<'ast> Visit<'ast> for PathCollector {
    fn visit_path(&mut self, p: &'ast syn::Path) {
        let segs: Vec<String> = p.segments.iter().map(|s| s.ident.to_string()).collect();
        if segs.len() > 1 {
            self.paths.push(segs);
        }
        syn::visit::visit_path(self, p);
    }
    fn visit_item_mod(&mut self, m: &'ast syn::ItemMod) {
        // Inline modules are read as modules of their own.
        let _ = m;
    }
    fn visit_item_use(&mut self, _: &'ast syn::ItemUse) {}
    fn visit_attribute(&mut self, _: &'ast syn::Attribute) {}
    fn visit_item(&mut self, i: &'ast syn::Item) {
        let attrs: &[syn::Attribute] = match i {
            syn::Item::Fn(x) => &x.attrs,
            syn::Item::Impl(x) => &x.attrs,
            syn::Item::Struct(x) => &x.attrs,
            syn::Item::Enum(x) => &x.attrs,
            syn::Item::Const(x) => &x.attrs,
            syn::Item::Static(x) => &x.attrs,
            syn::Item::Trait(x) => &x.attrs,
            syn::Item::Type(x) => &x.attrs,
            _ => &[],
        };
        if !is_test_only(attrs) {
            syn::visit::visit_item(self, i);
        }
    }
    fn visit_impl_item_fn(&mut self, f: &'ast syn::ImplItemFn) {
        if !is_test_only(&f.attrs) {
            syn::visit::visit_impl_item_fn(self, f);
        }
    }
}

impl Crate {
    /// Reads the module tree under `root` (a `lib.rs` or `main.rs`).
    fn read(src: &Path) -> Result<Crate, String> {
        let mut c = Crate::default();
        c.lib_root = c.read_file(&src.join("lib.rs"), Tree::Lib, &[])?;
        let main = src.join("main.rs");
        if main.exists() {
            c.bin_root = Some(c.read_file(&main, Tree::Bin, &[])?);
        }
        Ok(c)
    }

    fn read_file(&mut self, file: &Path, tree: Tree, path: &[String]) -> Result<usize, String> {
        let text = std::fs::read_to_string(file).map_err(|e| format!("{}: {e}", file.display()))?;
        let parsed = syn::parse_file(&text).map_err(|e| format!("{}: {e}", file.display()))?;
        // Where the children of this file's module live.
        let name = file.file_name().and_then(|n| n.to_str()).unwrap_or("");
        let dir = if matches!(name, "lib.rs" | "main.rs" | "mod.rs") {
            file.parent().map(Path::to_path_buf).unwrap_or_default()
        } else {
            file.with_extension("")
        };
        self.read_items(&parsed.items, file, &dir, tree, path)
    }

    fn read_items(
        &mut self,
        items: &[syn::Item],
        file: &Path,
        dir: &Path,
        tree: Tree,
        path: &[String],
    ) -> Result<usize, String> {
        let me = self.modules.len();
        self.modules.push(Module {
            file: file.to_path_buf(),
            ..Module::default()
        });
        self.paths.push((tree, path.to_vec()));
        let mut code = PathCollector::default();
        for item in items {
            let (ident, attrs): (Option<&syn::Ident>, &[syn::Attribute]) = match item {
                syn::Item::Const(x) => (Some(&x.ident), &x.attrs),
                syn::Item::Enum(x) => (Some(&x.ident), &x.attrs),
                syn::Item::Fn(x) => (Some(&x.sig.ident), &x.attrs),
                syn::Item::Macro(x) => (x.ident.as_ref(), &x.attrs),
                syn::Item::Static(x) => (Some(&x.ident), &x.attrs),
                syn::Item::Struct(x) => (Some(&x.ident), &x.attrs),
                syn::Item::Trait(x) => (Some(&x.ident), &x.attrs),
                syn::Item::Type(x) => (Some(&x.ident), &x.attrs),
                syn::Item::Union(x) => (Some(&x.ident), &x.attrs),
                syn::Item::Impl(x) => (None, &x.attrs),
                syn::Item::Mod(x) => (None, &x.attrs),
                syn::Item::Use(x) => (None, &x.attrs),
                _ => (None, &[]),
            };
            if is_test_only(attrs) {
                continue;
            }
            if let Some(i) = ident {
                self.modules[me].items.insert(i.to_string());
            }
            match item {
                syn::Item::Mod(m) => {
                    let name = m.ident.to_string();
                    let mut child_path = path.to_vec();
                    child_path.push(name.clone());
                    let child = if let Some((_, inline)) = &m.content {
                        self.read_items(inline, file, &dir.join(&name), tree, &child_path)?
                    } else {
                        let flat = dir.join(format!("{name}.rs"));
                        let nested = dir.join(&name).join("mod.rs");
                        let f = if flat.exists() { flat } else { nested };
                        self.read_file(&f, tree, &child_path)?
                    };
                    self.modules[me].children.insert(name, child);
                }
                syn::Item::Use(u) => {
                    let mut leaves = Vec::new();
                    use_leaves(&u.tree, &mut Vec::new(), &mut leaves);
                    let public = !matches!(u.vis, syn::Visibility::Inherited);
                    for (name, written) in leaves {
                        self.references.push(Reference {
                            from: me,
                            tree,
                            path: written.clone(),
                            reexport: public,
                        });
                        if public {
                            if name == "*" {
                                self.modules[me].globs.push(written);
                            } else {
                                self.modules[me].reexports.insert(name, written);
                            }
                        }
                    }
                }
                other => code.visit_item(other),
            }
        }
        for p in code.paths {
            self.references.push(Reference {
                from: me,
                tree,
                path: p,
                reexport: false,
            });
        }
        Ok(me)
    }

    /// The absolute path (tree, segments without `crate`) a path written in module `from`
    /// names, or `None` where it leaves the crate (std, other crates, local names).
    fn absolute(&self, from: usize, tree: Tree, written: &[String]) -> Option<(Tree, Vec<String>)> {
        let (first, rest) = written.split_first()?;
        let here = self.paths[from].1.clone();
        match first.as_str() {
            "crate" => Some((tree, rest.to_vec())),
            "support_graph" => Some((Tree::Lib, rest.to_vec())),
            "self" => Some((tree, here.into_iter().chain(rest.iter().cloned()).collect())),
            "super" => {
                let mut base = here;
                base.pop();
                let mut rest = rest;
                while rest.first().map(String::as_str) == Some("super") {
                    base.pop();
                    rest = &rest[1..];
                }
                Some((tree, base.into_iter().chain(rest.iter().cloned()).collect()))
            }
            // A child module named without `self::` (2018 paths).
            name if self.modules[from].children.contains_key(name) => Some((
                tree,
                here.into_iter().chain(written.iter().cloned()).collect(),
            )),
            _ => None,
        }
    }

    /// The module that defines what an absolute path names (following re-exports).
    fn defining(&self, tree: Tree, path: &[String], depth: usize) -> Option<usize> {
        let mut m = match tree {
            Tree::Lib => self.lib_root,
            Tree::Bin => self.bin_root?,
        };
        for (k, seg) in path.iter().enumerate() {
            if let Some(&c) = self.modules[m].children.get(seg) {
                m = c;
                continue;
            }
            if self.modules[m].items.contains(seg) || depth > 8 {
                return Some(m);
            }
            if let Some(target) = self.modules[m].reexports.get(seg) {
                let (t, abs) = self.absolute(m, tree, target)?;
                let mut full = abs;
                full.extend(path[k + 1..].iter().cloned());
                return self.defining(t, &full, depth + 1).or(Some(m));
            }
            for g in &self.modules[m].globs {
                if let Some((t, mut abs)) = self.absolute(m, tree, g) {
                    abs.extend(path[k..].iter().cloned());
                    if let Some(d) = self.defining(t, &abs, depth + 1) {
                        return Some(d);
                    }
                }
            }
            return Some(m);
        }
        Some(m)
    }

    /// The file-to-file imports: (from, to) to the names taken.
    fn imports(&self) -> BTreeMap<(usize, usize), BTreeSet<String>> {
        let mut out: BTreeMap<(usize, usize), BTreeSet<String>> = BTreeMap::new();
        for r in self.references.iter().filter(|r| !r.reexport) {
            let Some((tree, abs)) = self.absolute(r.from, r.tree, &r.path) else {
                continue;
            };
            let Some(to) = self.defining(tree, &abs, 0) else {
                continue;
            };
            let (a, b) = (self.file_id(r.from), self.file_id(to));
            if a != b {
                let name = abs.last().cloned().unwrap_or_default();
                out.entry((a, b)).or_default().insert(name);
            }
        }
        out
    }

    /// Per module: the file of the module it is declared in, for the first module of each
    /// file (`None` for the crate roots and for inline modules, which share their file).
    fn parent_files(&self) -> Vec<Option<usize>> {
        let mut parent = vec![None; self.modules.len()];
        for (p, m) in self.modules.iter().enumerate() {
            for &child in m.children.values() {
                let (pf, cf) = (self.file_id(p), self.file_id(child));
                if pf != cf {
                    parent[cf] = Some(pf);
                }
            }
        }
        parent
    }

    /// The first module of the file a module lives in (inline modules share their file's).
    fn file_id(&self, m: usize) -> usize {
        let file = &self.modules[m].file;
        self.modules
            .iter()
            .position(|x| &x.file == file)
            .unwrap_or(m)
    }

    /// The layer a module sits in: the top-level module it is in.
    fn top(&self, m: usize) -> Option<String> {
        self.paths[m].1.first().cloned()
    }
}

/// The layer problems of the crate under `src`: imports that run up a layer, and loops.
fn problems(src: &Path) -> Result<Vec<String>, String> {
    let c = Crate::read(src)?;
    let imports = c.imports();
    let name = |m: usize| {
        c.modules[m]
            .file
            .strip_prefix(src.parent().unwrap_or(src))
            .unwrap_or(&c.modules[m].file)
            .display()
            .to_string()
    };
    let mut problems = Vec::new();
    // Upward imports, by the layer of the path as written and of the defining file.
    for r in &c.references {
        let Some(from_top) = c.top(r.from) else {
            continue;
        };
        let Some((tree, abs)) = c.absolute(r.from, r.tree, &r.path) else {
            continue;
        };
        let Some(from_layer) = layer_of(&from_top) else {
            problems.push(format!(
                "{}: module `{from_top}` is in no layer of ARCHITECTURE.md",
                name(r.from)
            ));
            continue;
        };
        let mut targets: Vec<String> = abs.first().cloned().into_iter().collect();
        if let Some(d) = c.defining(tree, &abs, 0)
            && let Some(t) = c.top(d)
        {
            targets.push(t);
        }
        for t in targets {
            if let Some(to_layer) = layer_of(&t)
                && to_layer > from_layer
            {
                problems.push(format!(
                    "{} imports {} from layer `{t}`, above its own layer `{from_top}`",
                    name(r.from),
                    abs.join("::")
                ));
            }
        }
    }
    // Loops: strongly connected components of the file graph (Tarjan). A module's own file
    // and its children's may use each other (the children use the types their module
    // declares, the module calls its children): that is how a Rust module is made, not a
    // loop. Every other pair of files counts.
    let parent = c.parent_files();
    let counts = |a: usize, b: usize| parent[a] != Some(b) && parent[b] != Some(a);
    let n = c.modules.len();
    let mut adj = vec![Vec::new(); n];
    for &(a, b) in imports.keys().filter(|&&(a, b)| counts(a, b)) {
        adj[a].push(b);
    }
    let components = strongly_connected(&adj);
    for comp in components.into_iter().filter(|c| c.len() > 1) {
        let set: BTreeSet<usize> = comp.iter().copied().collect();
        let mut ties = Vec::new();
        for (&(a, b), names) in &imports {
            if set.contains(&a) && set.contains(&b) && counts(a, b) {
                let names: Vec<&str> = names.iter().map(String::as_str).collect();
                ties.push(format!("{} -> {}: {}", name(a), name(b), names.join(", ")));
            }
        }
        problems.push(format!(
            "a loop of {} files:\n    {}",
            comp.len(),
            ties.join("\n    ")
        ));
    }
    problems.sort();
    problems.dedup();
    Ok(problems)
}

/// Tarjan's strongly connected components.
fn strongly_connected(adj: &[Vec<usize>]) -> Vec<Vec<usize>> {
    struct State<'a> {
        adj: &'a [Vec<usize>],
        index: Vec<Option<usize>>,
        low: Vec<usize>,
        on_stack: Vec<bool>,
        stack: Vec<usize>,
        next: usize,
        out: Vec<Vec<usize>>,
    }
    fn visit(s: &mut State, v: usize) {
        s.index[v] = Some(s.next);
        s.low[v] = s.next;
        s.next += 1;
        s.stack.push(v);
        s.on_stack[v] = true;
        for k in 0..s.adj[v].len() {
            let w = s.adj[v][k];
            match s.index[w] {
                None => {
                    visit(s, w);
                    s.low[v] = s.low[v].min(s.low[w]);
                }
                Some(iw) if s.on_stack[w] => s.low[v] = s.low[v].min(iw),
                Some(_) => {}
            }
        }
        if Some(s.low[v]) == s.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = s.stack.pop() {
                s.on_stack[w] = false;
                comp.push(w);
                if w == v {
                    break;
                }
            }
            s.out.push(comp);
        }
    }
    let n = adj.len();
    let mut s = State {
        adj,
        index: vec![None; n],
        low: vec![0; n],
        on_stack: vec![false; n],
        stack: Vec::new(),
        next: 0,
        out: Vec::new(),
    };
    for v in 0..n {
        if s.index[v].is_none() {
            visit(&mut s, v);
        }
    }
    s.out
}

#[test]
fn the_layers_hold_no_upward_import_and_no_loop() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let problems = problems(&src).unwrap_or_else(|e| panic!("reading the source: {e}"));
    assert!(
        problems.is_empty(),
        "{} problems with the layers of ARCHITECTURE.md:\n  {}",
        problems.len(),
        problems.join("\n  ")
    );
}

#[test]
fn architecture_md_names_every_layer() {
    let doc =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("ARCHITECTURE.md"))
            .unwrap_or_else(|e| panic!("ARCHITECTURE.md: {e}"));
    for layer in LAYERS.iter().flat_map(|l| l.iter()) {
        assert!(
            doc.contains(&format!("`{layer}`")),
            "ARCHITECTURE.md does not name the layer `{layer}`"
        );
    }
}

/// The checker finds what it is for: an upward import and a loop, each named with its files.
#[test]
fn an_upward_import_and_a_loop_are_found() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("temp dir: {e}"));
    let src = dir.path().join("src");
    let write = |p: &str, text: &str| {
        let path = src.join(p);
        std::fs::create_dir_all(path.parent().unwrap_or(&src))
            .unwrap_or_else(|e| panic!("{p}: {e}"));
        std::fs::write(&path, text).unwrap_or_else(|e| panic!("{p}: {e}"));
    };
    write("lib.rs", "pub mod frame;\npub mod graph;\npub mod util;\n");
    write(
        "frame/mod.rs",
        "mod a;\nmod b;\npub use a::A;\npub struct Frame;\nfn h() { let _ = b::B; }\n",
    );
    // a -> b -> a through the re-export in mod.rs; b and its module's file use each other,
    // which is no loop.
    write("frame/a.rs", "use super::b::B;\npub struct A(B);\n");
    write(
        "frame/b.rs",
        "pub struct B;\nfn f() { let _ = crate::frame::A; let _ = super::Frame; }\n",
    );
    write("graph/mod.rs", "pub struct Graph;\n");
    // util sits below graph.
    write(
        "util/mod.rs",
        "pub fn g() -> crate::graph::Graph { crate::graph::Graph }\n#[cfg(test)]\nmod tests { use crate::graph::Graph; }\n",
    );
    let found = problems(&src).unwrap_or_else(|e| panic!("{e}"));
    let text = found.join("\n");
    assert!(
        text.contains(
            "src/util/mod.rs imports graph::Graph from layer `graph`, above its own layer `util`"
        ),
        "{text}"
    );
    assert!(text.contains("a loop of 2 files"), "{text}");
    assert_eq!(text.matches("a loop of").count(), 1, "{text}");
    assert!(!text.contains("src/frame/mod.rs"), "{text}");
    assert!(
        text.contains("src/frame/a.rs -> src/frame/b.rs: B"),
        "{text}"
    );
    assert!(
        text.contains("src/frame/b.rs -> src/frame/a.rs: A"),
        "{text}"
    );
    // The test module's import is not counted.
    assert_eq!(found.len(), 2, "{text}");
}
