//! The command line's write paths on arbitrary choices of output paths: up to four outputs,
//! each one of a set of awkward paths (the input itself, a link to it, `..` and `.` detours, a
//! directory, a missing folder, a dangling link, an existing file, a new one) with its own
//! contents. As `coplan plan`, `generate` and `import-map` do, outputs that name an input
//! (`plan::same_file`) or an earlier output are refused, and the rest written with
//! `plan::write_atomic_all`. Checked: the input is never changed; the write is all or nothing
//! (on success every output reads back its contents; on an error every file that existed
//! holds what it held and no file was created); no temporary file is left behind.
// `tests/fuzz_corpus.rs` includes this file to replay the committed corpus on stable.
#![cfg_attr(not(test), no_main)]
use coplan::plan::{same_file, write_atomic_all};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[cfg(not(test))]
libfuzzer_sys::fuzz_target!(|data: &[u8]| check(data));

/// The output paths an input chooses from (relative to the scratch folder).
const PATHS: &[&str] = &[
    "in.txt",
    "link",
    "dir/../in.txt",
    "./in.txt",
    "dir/old.txt",
    "dir/./old.txt",
    "dir/new.txt",
    "new.txt",
    "missing/x.txt",
    "dir",
    "dangling",
    "link_dir/old.txt",
    "dir/link_up/in.txt",
];

/// Every regular file under `dir` (links not followed) with its bytes, by relative path.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let (p, t) = (e.path(), e.file_type().expect("a file type"));
            if t.is_dir() {
                todo.push(p);
            } else if t.is_file() {
                let rel = p.strip_prefix(dir).expect("inside").to_path_buf();
                out.insert(rel, std::fs::read(&p).expect("readable"));
            }
        }
    }
    out
}

/// A fresh scratch folder: `in.txt` (the input), `link` → it, `dir/old.txt`, `dangling` →
/// nowhere, `link_dir` → `dir`, `dir/link_up` → the folder itself.
fn scratch() -> PathBuf {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let root = std::env::temp_dir().join(format!("coplan-fuzz-write-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(root.join("dir")).expect("scratch folder");
    std::fs::write(root.join("in.txt"), b"the input").expect("input");
    std::fs::write(root.join("dir/old.txt"), b"old").expect("old file");
    #[cfg(unix)]
    {
        use std::os::unix::fs::symlink;
        symlink(root.join("in.txt"), root.join("link")).expect("link");
        symlink(root.join("nowhere"), root.join("dangling")).expect("dangling link");
        symlink(root.join("dir"), root.join("link_dir")).expect("folder link");
        symlink(&root, root.join("dir/link_up")).expect("link up");
    }
    root
}

/// One input: returns, or panics on a broken invariant.
pub fn check(data: &[u8]) {
    let Some((&n, mut rest)) = data.split_first() else {
        return;
    };
    let root = scratch();
    let input = root.join("in.txt");
    let mut outputs: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    for _ in 0..(n % 4) + 1 {
        let [choice, len, tail @ ..] = rest else {
            break;
        };
        let len = (*len as usize % 16).min(tail.len());
        let path = root.join(PATHS[*choice as usize % PATHS.len()]);
        let contents = tail[..len].to_vec();
        rest = &tail[len..];
        // the command line refuses an output that is an input or an earlier output
        if same_file(&path, &input) || outputs.iter().any(|(p, _)| same_file(p, &path)) {
            continue;
        }
        outputs.push((path, contents));
    }
    let before = snapshot(&root);
    let refs: Vec<(&Path, &[u8])> = outputs
        .iter()
        .map(|(p, c)| (p.as_path(), c.as_slice()))
        .collect();
    let written = write_atomic_all(&refs);
    let after = snapshot(&root);
    assert_eq!(
        after.get(Path::new("in.txt")).map(Vec::as_slice),
        Some(&b"the input"[..]),
        "the input changed"
    );
    match written {
        Ok(()) => {
            for (p, c) in &outputs {
                assert_eq!(
                    &std::fs::read(p).expect("an output reads back"),
                    c,
                    "{}",
                    p.display()
                );
            }
            // nothing but the outputs changed or appeared
            for (rel, bytes) in &after {
                let is_output = outputs.iter().any(|(p, _)| same_file(p, &root.join(rel)));
                assert!(
                    is_output || before.get(rel) == Some(bytes),
                    "{} changed or appeared",
                    rel.display()
                );
            }
        }
        Err((path, _)) => assert_eq!(
            before,
            after,
            "a failed write to {} left changes",
            path.display()
        ),
    }
    let _ = std::fs::remove_dir_all(&root);
}
