//! The layering check: inside each crate of the workspace no module imports one that imports
//! it back, directly or around a circle.
//!
//! Each crate's module tree is read from its root (`src/lib.rs`, `src/main.rs`, `src/bin/*`,
//! `tests/*`, `benches/*`) through its `mod x;` declarations, `x.rs` and `x/mod.rs` alike. A
//! module depends on another where it names it by a path: `use crate::…`, `crate::x::…`,
//! `super::…`, `self::…`, or a path that starts with one of its own child modules. Each file
//! is parsed with `syn`, so comments and literals are no paths; every item marked
//! `#[cfg(test)]` is left out: a `mod tests` may reach anywhere in its crate (its `super::` is
//! its own file) without making the crate's layers circular. The arguments of a macro are read
//! where they parse as expressions (`vec![…]`, `format!(…)`). Two kinds of reference are not
//! dependencies: a module naming one of its ancestors (the parent that declares it, whose
//! `mod.rs` only re-exports), and paths through the crate root, which declares every module.
//!
//! The same rules as the project's stand-alone script, in Rust so that it runs in `cargo test`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use syn::punctuated::Punctuated;
use syn::visit::Visit;

/// The module graph of one crate: its modules (by path, `a::b`) and who names whom.
#[derive(Debug)]
struct CrateGraph {
    /// The package name, with the root file when it is not the package's main target.
    name: String,
    /// `edges[m]`: the modules that module `m` names. Every module is a key.
    edges: BTreeMap<String, BTreeSet<String>>,
}

/// Every circle in the crates of the workspace at `repo`, as `crate: a <-> b <-> c` lines.
fn repo_circles(repo: &Path) -> Vec<String> {
    let mut packages: Vec<PathBuf> = std::fs::read_dir(repo.join("crates"))
        .unwrap()
        .filter_map(|e| Some(e.ok()?.path()))
        .filter(|p| p.join("Cargo.toml").is_file())
        .collect();
    packages.push(repo.join("tests"));
    packages.sort();
    let mut out = Vec::new();
    for package in packages {
        for graph in package_graphs(&package) {
            for circle in circles(&graph) {
                out.push(format!("{}: {}", graph.name, circle.join(" <-> ")));
            }
        }
    }
    out
}

/// The module graphs of every crate (library, binaries, test and bench targets) of the package
/// in `dir`.
fn package_graphs(dir: &Path) -> Vec<CrateGraph> {
    let manifest = std::fs::read_to_string(dir.join("Cargo.toml")).unwrap();
    let package = manifest
        .lines()
        .find_map(|l| {
            let value = l.trim().strip_prefix("name")?.trim().strip_prefix('=')?;
            Some(value.trim().trim_matches('"').to_string())
        })
        .unwrap_or_else(|| panic!("{}: no package name", dir.display()));
    let mut roots: Vec<PathBuf> = ["src/lib.rs", "src/main.rs"]
        .iter()
        .map(|r| dir.join(r))
        .filter(|p| p.is_file())
        .collect();
    for folder in ["src/bin", "tests", "benches", "examples"] {
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir.join(folder))
            .into_iter()
            .flatten()
            .filter_map(|e| Some(e.ok()?.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "rs"))
            .collect();
        files.sort();
        roots.extend(files);
    }
    let trees: Vec<(PathBuf, ModuleTree)> = roots
        .into_iter()
        .map(|root| {
            let tree = module_tree(&root);
            (root, tree)
        })
        .collect();
    // A file that another root declares as its module (tests/presets.rs under tests/main.rs)
    // is part of that crate, not a crate of its own.
    let declared: BTreeSet<PathBuf> = trees
        .iter()
        .flat_map(|(_, tree)| tree.files.iter().skip(1).map(|f| f.path.clone()))
        .collect();
    trees
        .into_iter()
        .filter(|(root, _)| !declared.contains(root))
        .enumerate()
        .map(|(i, (root, tree))| {
            let name = if i == 0 {
                package.clone()
            } else {
                let rel = root.strip_prefix(dir).unwrap_or(&root);
                format!("{package} ({})", rel.display())
            };
            CrateGraph {
                name,
                edges: tree.edges(),
            }
        })
        .collect()
}

/// One source file of a crate and the module it is.
#[derive(Debug)]
struct ModuleFile {
    path: PathBuf,
    /// Its module path (empty for the crate root).
    module: Vec<String>,
}

/// What one crate's files declare and name, before resolution.
#[derive(Debug, Default)]
struct ModuleTree {
    /// The files, the crate root first.
    files: Vec<ModuleFile>,
    /// Every module (file or inline) → the index of the file that holds it.
    modules: BTreeMap<Vec<String>, usize>,
    /// (file index, the module the path is written in, the path's segments).
    paths: Vec<(usize, Vec<String>, Vec<String>)>,
}

/// Reads the crate whose root file is `root`, following its `mod x;` declarations.
fn module_tree(root: &Path) -> ModuleTree {
    let mut tree = ModuleTree::default();
    let mut queue = vec![(root.to_path_buf(), Vec::new(), root_dir(root))];
    while let Some((path, module, child_dir)) = queue.pop() {
        let Ok(src) = std::fs::read_to_string(&path) else {
            continue; // A declared module whose file is missing: the compiler says so.
        };
        let file = tree.files.len();
        tree.files.push(ModuleFile {
            path: path.clone(),
            module: module.clone(),
        });
        tree.modules.insert(module.clone(), file);
        let scan = scan_file(&src, &module, &path);
        for inline in scan.inline_modules {
            tree.modules.insert(inline, file);
        }
        for (scope, segments) in scan.paths {
            tree.paths.push((file, scope, segments));
        }
        for child in scan.child_files {
            // `mod b;` inside `mod a { … }` of this file lives in <child dir>/a/b.rs.
            let mut dir = child_dir.clone();
            for inline in &child[module.len()..child.len() - 1] {
                dir.push(inline);
            }
            let name = child.last().unwrap();
            let flat = dir.join(format!("{name}.rs"));
            let file_path = if flat.is_file() {
                flat
            } else {
                dir.join(name).join("mod.rs")
            };
            let grandchild_dir = if file_path.ends_with("mod.rs") {
                file_path.parent().unwrap().to_path_buf()
            } else {
                dir.join(name)
            };
            queue.push((file_path, child, grandchild_dir));
        }
    }
    tree
}

/// The folder in which a crate root's `mod x;` files live: its own.
fn root_dir(root: &Path) -> PathBuf {
    root.parent().unwrap().to_path_buf()
}

impl ModuleTree {
    /// The dependency edges between the crate's file modules, by module path.
    fn edges(&self) -> BTreeMap<String, BTreeSet<String>> {
        let name = |file: usize| self.files[file].module.join("::");
        let mut edges: BTreeMap<String, BTreeSet<String>> = self
            .files
            .iter()
            .filter(|f| !f.module.is_empty())
            .map(|f| (f.module.join("::"), BTreeSet::new()))
            .collect();
        for (file, scope, segments) in &self.paths {
            let Some(target) = self.resolve(scope, segments) else {
                continue;
            };
            let (from, to) = (&self.files[*file].module, &self.files[target].module);
            // The root and the ancestors declare their children; naming them is not a layer.
            if from.is_empty() || to.is_empty() || from.starts_with(to) {
                continue;
            }
            edges.get_mut(&name(*file)).unwrap().insert(name(target));
        }
        edges
    }

    /// The file holding the module that `segments`, written in module `scope`, points into.
    fn resolve(&self, scope: &[String], segments: &[String]) -> Option<usize> {
        let (mut base, rest) = match segments[0].as_str() {
            "crate" => (Vec::new(), &segments[1..]),
            "self" => (scope.to_vec(), &segments[1..]),
            "super" => {
                let supers = segments.iter().take_while(|s| *s == "super").count();
                let keep = scope.len().checked_sub(supers)?;
                (scope[..keep].to_vec(), &segments[supers..])
            }
            first => {
                let mut child = scope.to_vec();
                child.push(first.to_string());
                if !self.modules.contains_key(&child) {
                    return None; // Another crate, or an item in scope.
                }
                (scope.to_vec(), segments)
            }
        };
        base.extend(rest.iter().filter(|s| *s != "self").cloned());
        (1..=base.len())
            .rev()
            .find_map(|len| self.modules.get(&base[..len]).copied())
    }
}

/// What one file declares and names.
#[derive(Debug, Default)]
struct FileScan {
    /// `mod x;` declarations (not under `#[cfg(test)]`), by full module path.
    child_files: Vec<Vec<String>>,
    /// `mod x { … }` blocks (not under `#[cfg(test)]`), by full module path.
    inline_modules: Vec<Vec<String>>,
    /// (the module a path is written in, the path's segments up to its last name).
    paths: Vec<(Vec<String>, Vec<String>)>,
}

/// Reads the declarations and paths of `src`, the file `path` that is module `module`.
fn scan_file(src: &str, module: &[String], path: &Path) -> FileScan {
    let file = syn::parse_file(src).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut scanner = Scanner {
        scope: module.to_vec(),
        scan: FileScan::default(),
    };
    scanner.visit_file(&file);
    scanner.scan
}

/// Walks a parsed file, in the module `scope` (inline modules push onto it).
struct Scanner {
    scope: Vec<String>,
    scan: FileScan,
}

/// Whether `attrs` hold `#[cfg(test)]` (exactly: not `cfg(all(test, …))`).
fn is_cfg_test(attrs: &[syn::Attribute]) -> bool {
    attrs.iter().any(|a| {
        a.path().is_ident("cfg") && a.parse_args::<syn::Ident>().is_ok_and(|i| i == "test")
    })
}

/// The attributes of an item.
fn item_attrs(item: &syn::Item) -> &[syn::Attribute] {
    use syn::Item;
    match item {
        Item::Const(i) => &i.attrs,
        Item::Enum(i) => &i.attrs,
        Item::ExternCrate(i) => &i.attrs,
        Item::Fn(i) => &i.attrs,
        Item::ForeignMod(i) => &i.attrs,
        Item::Impl(i) => &i.attrs,
        Item::Macro(i) => &i.attrs,
        Item::Mod(i) => &i.attrs,
        Item::Static(i) => &i.attrs,
        Item::Struct(i) => &i.attrs,
        Item::Trait(i) => &i.attrs,
        Item::TraitAlias(i) => &i.attrs,
        Item::Type(i) => &i.attrs,
        Item::Union(i) => &i.attrs,
        Item::Use(i) => &i.attrs,
        _ => &[],
    }
}

impl<'ast> Visit<'ast> for Scanner {
    fn visit_item(&mut self, item: &'ast syn::Item) {
        if !is_cfg_test(item_attrs(item)) {
            syn::visit::visit_item(self, item);
        }
    }

    fn visit_impl_item(&mut self, item: &'ast syn::ImplItem) {
        let attrs: &[syn::Attribute] = match item {
            syn::ImplItem::Const(i) => &i.attrs,
            syn::ImplItem::Fn(i) => &i.attrs,
            syn::ImplItem::Type(i) => &i.attrs,
            syn::ImplItem::Macro(i) => &i.attrs,
            _ => &[],
        };
        if !is_cfg_test(attrs) {
            syn::visit::visit_impl_item(self, item);
        }
    }

    fn visit_item_mod(&mut self, m: &'ast syn::ItemMod) {
        let mut child = self.scope.clone();
        child.push(m.ident.to_string());
        match &m.content {
            None => self.scan.child_files.push(child),
            Some((_, items)) => {
                self.scan.inline_modules.push(child.clone());
                let outer = std::mem::replace(&mut self.scope, child);
                for item in items {
                    self.visit_item(item);
                }
                self.scope = outer;
            }
        }
    }

    fn visit_item_use(&mut self, u: &'ast syn::ItemUse) {
        // `use ::other_crate::…` names another crate.
        if u.leading_colon.is_some() {
            return;
        }
        let mut leaves = Vec::new();
        use_tree(&u.tree, Vec::new(), &mut leaves);
        for leaf in leaves {
            self.scan.paths.push((self.scope.clone(), leaf));
        }
    }

    fn visit_path(&mut self, p: &'ast syn::Path) {
        if p.leading_colon.is_none() && p.segments.len() > 1 {
            let segments = p.segments.iter().map(|s| s.ident.to_string()).collect();
            self.scan.paths.push((self.scope.clone(), segments));
        }
        // Generic arguments hold paths too.
        syn::visit::visit_path(self, p);
    }

    fn visit_macro(&mut self, mac: &'ast syn::Macro) {
        syn::visit::visit_macro(self, mac);
        // The arguments of a macro that takes expressions (`vec![…]`, `format!(…)`,
        // `assert_eq!(…)`); syn leaves a macro's body unparsed.
        let exprs = Punctuated::<syn::Expr, syn::Token![,]>::parse_terminated;
        if let Ok(args) = mac.parse_body_with(exprs) {
            for e in &args {
                self.visit_expr(e);
            }
        }
    }
}

/// Pushes each path that use tree `tree` under `prefix` imports into `out` (`self` kept as a
/// segment, a glob as its module, a rename as the name it renames).
fn use_tree(tree: &syn::UseTree, mut prefix: Vec<String>, out: &mut Vec<Vec<String>>) {
    match tree {
        syn::UseTree::Path(p) => {
            prefix.push(p.ident.to_string());
            use_tree(&p.tree, prefix, out);
        }
        syn::UseTree::Name(n) => {
            prefix.push(n.ident.to_string());
            out.push(prefix);
        }
        syn::UseTree::Rename(r) => {
            prefix.push(r.ident.to_string());
            out.push(prefix);
        }
        syn::UseTree::Glob(_) => {
            if !prefix.is_empty() {
                out.push(prefix);
            }
        }
        syn::UseTree::Group(g) => {
            for t in &g.items {
                use_tree(t, prefix.clone(), out);
            }
        }
    }
}

/// The strongly connected components of more than one module (Tarjan's algorithm), each
/// sorted, in order of their first module.
fn circles(graph: &CrateGraph) -> Vec<Vec<String>> {
    struct Tarjan<'g> {
        edges: &'g BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'g str, usize>,
        low: BTreeMap<&'g str, usize>,
        stack: Vec<&'g str>,
        on_stack: BTreeSet<&'g str>,
        found: Vec<Vec<String>>,
    }
    impl<'g> Tarjan<'g> {
        fn visit(&mut self, v: &'g str) {
            let n = self.index.len();
            self.index.insert(v, n);
            self.low.insert(v, n);
            self.stack.push(v);
            self.on_stack.insert(v);
            let edges = self.edges;
            for w in &edges[v] {
                let w = w.as_str();
                if !self.index.contains_key(w) {
                    self.visit(w);
                    let low = self.low[v].min(self.low[w]);
                    self.low.insert(v, low);
                } else if self.on_stack.contains(w) {
                    let low = self.low[v].min(self.index[w]);
                    self.low.insert(v, low);
                }
            }
            if self.low[v] == self.index[v] {
                let mut component = Vec::new();
                loop {
                    let w = self.stack.pop().unwrap();
                    self.on_stack.remove(w);
                    component.push(w.to_string());
                    if w == v {
                        break;
                    }
                }
                if component.len() > 1 {
                    component.sort();
                    self.found.push(component);
                }
            }
        }
    }
    let mut t = Tarjan {
        edges: &graph.edges,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on_stack: BTreeSet::new(),
        found: Vec::new(),
    };
    for v in graph.edges.keys() {
        if !t.index.contains_key(v.as_str()) {
            t.visit(v);
        }
    }
    t.found.sort();
    t.found
}

#[test]
fn no_module_imports_one_that_imports_it_back() {
    let circles = repo_circles(&crate::common::repo_root());
    assert!(
        circles.is_empty(),
        "modules that import each other, directly or around a circle (break each circle by \
         moving what both sides need into a module below them):\n{}",
        circles
            .iter()
            .map(|c| format!("circle: {c}"))
            .collect::<Vec<_>>()
            .join("\n")
    );
}

/// Writes a package named `fake` into `dir` from (path, text) pairs.
fn fake_package(dir: &Path, files: &[(&str, &str)]) {
    std::fs::write(dir.join("Cargo.toml"), "[package]\nname = \"fake\"\n").unwrap();
    for (path, text) in files {
        let path = dir.join(path);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, text).unwrap();
    }
}

/// A fake crate with a `mod.rs` folder, a nested module, an inline module, test modules and
/// literals that mention other modules; `inner` (below `b`) either names `a` or not.
fn fake_crate_files(inner: &str) -> Vec<(&'static str, String)> {
    vec![
        ("src/lib.rs", "pub mod a;\nmod b;\npub mod c;\n".into()),
        (
            "src/a.rs",
            "use crate::b::B;\nuse crate::c::{self, C};\npub struct A;\n".into(),
        ),
        (
            "src/b/mod.rs",
            "mod inner;\npub use inner::Inner;\npub struct B;\n\
             mod local { pub fn f() -> super::B { super::B } }\n\
             #[cfg(test)]\nmod tests;\n"
                .into(),
        ),
        ("src/b/inner.rs", inner.into()),
        // If it were read, this test-only file would close a circle b -> a -> b.
        ("src/b/tests.rs", "use crate::a::A;\n".into()),
        (
            "src/c.rs",
            "//! Not `crate::a`: comments are no paths, /* nor crate::a::A */ here.\n\
             pub struct C;\n\
             pub const TEXT: &str = \"use crate::a::A;\";\n\
             pub const RAW: &str = r#\"crate::a::A \"quoted\"\"#;\n\
             pub fn pick<'x>(s: &'x str) -> char { let _ = s; '\"' }\n\
             #[cfg(test)]\nmod tests {\n    use super::*;\n    use crate::a::A;\n    \
             fn t() { let _ = (A, C, crate::a::A); }\n}\n"
                .into(),
        ),
    ]
}

fn fake_graph(inner: &str) -> CrateGraph {
    let dir = tempfile::tempdir().unwrap();
    let files = fake_crate_files(inner);
    let files: Vec<(&str, &str)> = files.iter().map(|(p, t)| (*p, t.as_str())).collect();
    fake_package(dir.path(), &files);
    let mut graphs = package_graphs(dir.path());
    assert_eq!(graphs.len(), 1);
    graphs.pop().unwrap()
}

#[test]
fn a_circle_through_a_nested_module_is_found() {
    let graph = fake_graph("pub struct Inner(pub super::super::a::A);\n");
    let edges: Vec<String> = graph
        .edges
        .iter()
        .flat_map(|(from, to)| to.iter().map(move |t| format!("{from} -> {t}")))
        .collect();
    assert_eq!(
        edges,
        ["a -> b", "a -> c", "b -> b::inner", "b::inner -> a"],
        "{graph:?}"
    );
    assert_eq!(circles(&graph), [["a", "b", "b::inner"]]);
}

#[test]
fn a_crate_without_a_circle_passes() {
    let graph = fake_graph("pub struct Inner;\nfn f() -> super::B { crate::b::B }\n");
    let edges: Vec<String> = graph
        .edges
        .iter()
        .flat_map(|(from, to)| to.iter().map(move |t| format!("{from} -> {t}")))
        .collect();
    // `inner` names only its parent, `c`'s tests and literals name `a` without counting.
    assert_eq!(edges, ["a -> b", "a -> c", "b -> b::inner"], "{graph:?}");
    assert!(circles(&graph).is_empty());
}

#[test]
fn two_modules_naming_each_other_are_a_circle_and_a_test_module_is_not() {
    let dir = tempfile::tempdir().unwrap();
    fake_package(
        dir.path(),
        &[
            ("src/main.rs", "mod x;\nmod y;\nmod z;\nfn main() {}\n"),
            ("src/x.rs", "pub fn f() { crate::y::g() }\n"),
            (
                "src/y.rs",
                "use super::x;\npub fn g() {}\npub fn h() { x::f() }\n",
            ),
            (
                "src/z.rs",
                "pub fn k() { crate::x::f() }\n#[cfg(test)]\nmod tests { use crate::z; }\n",
            ),
        ],
    );
    let graphs = package_graphs(dir.path());
    assert_eq!(graphs.len(), 1);
    assert_eq!(circles(&graphs[0]), [["x", "y"]]);
}
