//! The README's "Render your own scene" example runs verbatim: every `embrace` command of the
//! block after `<!-- readme-example -->` exits 0 and writes the files its `-o`/`--png` name.
//! It runs in a scratch folder whose `assets/` links to the optional third-party assets beside
//! the checkout, and skips (saying so) when they are absent.

use std::path::Path;
use std::process::Command;

const MARKER: &str = "<!-- readme-example -->";

/// The `embrace` command lines of the fenced block after the marker, backslash continuations
/// joined, each split into words (the example uses no quoting, so whitespace splitting is the
/// shell's own result).
fn example_commands(readme: &str) -> Result<Vec<Vec<String>>, String> {
    let after = readme.split_once(MARKER).ok_or(format!("README.md has no {MARKER} line"))?.1;
    let mut lines = after.lines().skip_while(|l| l.trim().is_empty());
    let fence = lines.next().unwrap_or("");
    if !fence.trim_start().starts_with("```") {
        return Err(format!("README.md: {MARKER} is not followed by a fenced block (found {fence:?})"));
    }
    let mut body = Vec::new();
    for line in lines {
        if line.trim_start().starts_with("```") {
            break;
        }
        body.push(line);
    }
    let mut joined = Vec::new();
    let mut current = String::new();
    for line in body {
        match line.trim_end().strip_suffix('\\') {
            Some(head) => {
                current.push_str(head);
                current.push(' ');
            }
            None => {
                current.push_str(line);
                joined.push(std::mem::take(&mut current));
            }
        }
    }
    if !current.trim().is_empty() {
        joined.push(current);
    }
    let commands: Vec<Vec<String>> = joined
        .iter()
        .map(|l| l.trim())
        .filter(|l| l.starts_with("embrace "))
        .map(|l| l.split_whitespace().map(str::to_owned).collect())
        .collect();
    if commands.is_empty() {
        return Err("README.md: the example block holds no `embrace` command".into());
    }
    Ok(commands)
}

/// The files a command writes that the test checks: the values of `-o`, `--output` and `--png`.
fn outputs(words: &[String]) -> Vec<String> {
    words.windows(2).filter(|w| matches!(w[0].as_str(), "-o" | "--output" | "--png")).map(|w| w[1].clone()).collect()
}

#[test]
fn readme_example_block_is_found_and_parsed() {
    let text = "x\n<!-- readme-example -->\n```sh\nembrace info a.glb\nembrace render a.glb \\\n    --spp 4 -o b.exr --png c.png\nls\n```\nembrace not-in-block\n";
    let commands = example_commands(text).expect("parsed");
    assert_eq!(commands.len(), 2);
    assert_eq!(commands[1], ["embrace", "render", "a.glb", "--spp", "4", "-o", "b.exr", "--png", "c.png"]);
    assert_eq!(outputs(&commands[1]), ["b.exr", "c.png"]);
    assert!(example_commands("no marker here").is_err());
    assert!(example_commands("<!-- readme-example -->\n```sh\nls\n```\n").is_err());
    assert!(example_commands("<!-- readme-example -->\ntext\n").is_err());
}

#[test]
fn readme_example_runs() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).expect("README.md is readable");
    // Parsed before the skip, so a missing or empty block fails even without the assets.
    let commands = example_commands(&readme).unwrap_or_else(|e| panic!("{e}"));
    let assets = root.join("../shared/assets");
    if !assets.is_dir() {
        eprintln!("skipped: the README example needs the optional assets in {}", assets.display());
        return;
    }
    let dir = tempfile::tempdir().expect("scratch folder");
    std::os::unix::fs::symlink(&assets, dir.path().join("assets")).expect("symlink assets");
    for words in &commands {
        let line = words.join(" ");
        let out = Command::new(env!("CARGO_BIN_EXE_embrace"))
            .args(&words[1..])
            .current_dir(dir.path())
            .output()
            .expect("embrace runs");
        assert!(
            out.status.success(),
            "README example `{line}` exited {:?}: {}",
            out.status.code(),
            String::from_utf8_lossy(&out.stderr)
        );
        for file in outputs(words) {
            let len = std::fs::metadata(dir.path().join(&file)).map(|m| m.len()).unwrap_or(0);
            assert!(len > 0, "README example `{line}` did not write {file}");
        }
    }
}
