//! The book is built from the code: every `{{#include}}` names a file and an anchor that exist
//! and hold code (mdBook renders a missing one as an empty block without complaint), every
//! figure it shows is one the crate writes (`dvrlab figures`), its chapters follow the
//! lecture's order, and each chapter ends with "Try it".

use dvrlab::lessons::LESSONS;
use std::path::{Path, PathBuf};

fn book() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("book/src")
}

/// Every markdown file of the book, with its text.
fn pages() -> Vec<(PathBuf, String)> {
    let mut out = Vec::new();
    let mut dirs = vec![book()];
    while let Some(dir) = dirs.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() && p.file_name().unwrap() != "figures" {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "md") {
                let text = std::fs::read_to_string(&p).unwrap();
                out.push((p, text));
            }
        }
    }
    out.sort();
    out
}

/// The `{{#include PATH}}`, `{{#include PATH:ANCHOR}}` and `{{#rustdoc_include …}}` directives
/// of a page: (path, anchor).
fn includes(text: &str) -> Vec<(String, Option<String>)> {
    let mut out = Vec::new();
    for part in text.split("{{#").skip(1) {
        let body = &part[..part.find("}}").expect("closed directive")];
        let Some(arg) = body
            .strip_prefix("include ")
            .or_else(|| body.strip_prefix("rustdoc_include "))
        else {
            continue;
        };
        let arg = arg.trim();
        match arg.rsplit_once(':') {
            Some((path, anchor)) if !anchor.chars().all(|c| c.is_ascii_digit()) => {
                out.push((path.to_string(), Some(anchor.to_string())))
            }
            _ => out.push((arg.to_string(), None)),
        }
    }
    out
}

#[test]
fn every_include_names_an_existing_non_empty_anchor() {
    let mut count = 0;
    for (page, text) in pages() {
        for (path, anchor) in includes(&text) {
            count += 1;
            // A table the crate measures: written by `dvrlab figures` with the figures.
            if let Some(table) = path.strip_prefix("figures/") {
                let tables = dvrlab::book::tables();
                assert!(
                    tables.iter().any(|(file, _)| *file == table),
                    "{}: {path} is not a table `dvrlab figures` writes",
                    page.display()
                );
                continue;
            }
            let file = page.parent().unwrap().join(&path);
            let source = std::fs::read_to_string(&file)
                .unwrap_or_else(|e| panic!("{}: {path}: {e}", page.display()));
            let Some(anchor) = anchor else {
                assert!(
                    !source.trim().is_empty(),
                    "{}: {path} is empty",
                    page.display()
                );
                continue;
            };
            let start = format!("ANCHOR: {anchor}");
            let end = format!("ANCHOR_END: {anchor}");
            let lines: Vec<&str> = source.lines().collect();
            let begin = lines
                .iter()
                .position(|l| l.contains(&start) && !l.contains(&end))
                .unwrap_or_else(|| panic!("{}: no anchor {anchor} in {path}", page.display()));
            let finish = lines[begin..]
                .iter()
                .position(|l| l.contains(&end))
                .unwrap_or_else(|| {
                    panic!("{}: anchor {anchor} in {path} never ends", page.display())
                });
            let body: Vec<&&str> = lines[begin + 1..begin + finish]
                .iter()
                .filter(|l| !l.trim().is_empty() && !l.contains("ANCHOR"))
                .collect();
            assert!(
                body.len() >= 2,
                "{}: anchor {anchor} in {path} holds almost nothing",
                page.display()
            );
        }
    }
    assert!(
        count >= 12,
        "only {count} includes: the book shows the code"
    );
}

/// The lab stages' code is the students' to write: only the solutions appendix includes it
/// (the lab anchors, and the anchors around them).
#[test]
fn only_the_solutions_appendix_shows_the_labs_code() {
    let mut solutions: Vec<&str> = dvrlab::labs::LABS.iter().map(|l| l.source.1).collect();
    solutions.extend([
        "riemann_step",
        "emission_terms",
        "lut_lookup",
        "trilinear",
        "central_normal",
        "normal",
        "phong_terms",
        "front_to_back",
    ]);
    let mut shown = Vec::new();
    for (page, text) in pages() {
        let in_appendix = page.ends_with("appendix/solutions.md");
        for (_, anchor) in includes(&text) {
            let Some(anchor) = anchor else { continue };
            let is_solution = solutions.contains(&anchor.as_str());
            assert!(
                in_appendix || !is_solution,
                "{} includes {anchor}, a lab's solution",
                page.display()
            );
            if in_appendix && is_solution {
                shown.push(anchor);
            }
        }
    }
    assert!(
        shown.len() >= dvrlab::labs::LABS.len(),
        "the solutions appendix shows {shown:?}: fewer than one per lab"
    );
}

/// Figures the crate writes: lessonNN/<a registry figure> and appendix/<a symptom>.
fn written_figures() -> Vec<String> {
    let mut out: Vec<String> = LESSONS
        .iter()
        .flat_map(|l| {
            l.figures
                .iter()
                .map(move |f| format!("lesson{:02}/{}", l.number, f.file))
        })
        .collect();
    out.extend(
        dvrlab::demos::troubleshooting()
            .iter()
            .map(|t| format!("appendix/{}", t.file)),
    );
    out
}

#[test]
fn every_figure_shown_is_one_the_crate_writes() {
    let written = written_figures();
    let mut shown = Vec::new();
    for (page, text) in pages() {
        for part in text.split("](").skip(1) {
            let target = &part[..part.find(')').unwrap()];
            if !target.ends_with(".png") {
                continue;
            }
            let Some((_, figure)) = target.split_once("figures/") else {
                panic!("{}: {target} is not under figures/", page.display());
            };
            assert!(
                written.iter().any(|w| w == figure),
                "{}: {figure} is not a figure `dvrlab figures` writes",
                page.display()
            );
            shown.push(figure.to_string());
        }
    }
    // Every lesson shows at least one of its figures, and the gallery all of its own.
    for l in LESSONS {
        let prefix = format!("lesson{:02}/", l.number);
        assert!(
            shown.iter().any(|s| s.starts_with(&prefix)),
            "the book shows no figure of lesson {}",
            l.number
        );
    }
    for t in dvrlab::demos::troubleshooting() {
        assert!(
            shown.contains(&format!("appendix/{}", t.file)),
            "{}",
            t.file
        );
    }
}

/// The chapters in SUMMARY.md, in order: the lecture's (theory, implementation, errors), the
/// acceleration and GPU ray-casting lessons beyond it, then the appendix; every page exists, every chapter's file
/// carries its lesson's number, and every chapter ends with a "Try it" section.
#[test]
fn chapters_follow_the_lecture_and_end_with_try_it() {
    let summary = std::fs::read_to_string(book().join("SUMMARY.md")).unwrap();
    let linked: Vec<String> = summary
        .split("](")
        .skip(1)
        .map(|p| p[..p.find(')').unwrap()].to_string())
        .collect();
    for l in &linked {
        assert!(
            book().join(l).is_file(),
            "SUMMARY links {l}, which is missing"
        );
    }
    let chapters: Vec<&String> = linked
        .iter()
        .filter(|l| l.starts_with(char::is_numeric))
        .collect();
    let order = [
        "optical-model",
        "riemann-sum",
        "classification",
        "reconstruction",
        "normals",
        "illumination",
        "traversal",
        "hardware",
        "errors",
        "acceleration",
        "raycasting",
        "tf2d",
    ];
    assert_eq!(chapters.len(), order.len(), "{chapters:?}");
    // A chapter's file carries its lesson's number (lesson 1 spans the optical model and
    // the Riemann sum), and every lesson of the registry has a chapter.
    let lesson_of = [1, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11];
    for (c, n) in chapters.iter().zip(lesson_of) {
        assert!(
            c.starts_with(&format!("{n:02}-")),
            "{c} is not numbered as lesson {n}"
        );
        assert!(
            LESSONS.iter().any(|l| l.number == n),
            "{c}: no lesson {n} in the registry"
        );
    }
    assert_eq!(LESSONS.len(), 11, "one chapter per lesson");
    for (c, want) in chapters.iter().zip(order) {
        assert!(c.contains(want), "{c} where the lecture has {want}");
        let text = std::fs::read_to_string(book().join(c)).unwrap();
        let last = text.rsplit("\n## ").next().unwrap();
        assert!(last.starts_with("Try it"), "{c} does not end with Try it");
        assert!(
            last.contains("dvrlab") || last.contains("--example"),
            "{c}: no command"
        );
        assert!(last.contains("Viewer"), "{c}: no viewer toggle");
    }
    let pages: Vec<String> = pages()
        .iter()
        .map(|(p, _)| p.strip_prefix(book()).unwrap().display().to_string())
        .filter(|p| p != "SUMMARY.md")
        .collect();
    for p in pages {
        assert!(linked.contains(&p), "{p} is not in SUMMARY.md");
    }
}

/// No page holds a control character: a formula's `\alpha` or `\frac` written through a
/// string that read its escapes becomes a bell or a form feed, which KaTeX cannot parse and
/// leaves as raw text.
#[test]
fn no_page_holds_a_control_character() {
    for (page, text) in pages() {
        let bad: Vec<(usize, char)> = text
            .char_indices()
            .filter(|(_, c)| c.is_control() && *c != '\n')
            .collect();
        assert!(
            bad.is_empty(),
            "{}: control characters at {bad:?}",
            page.display()
        );
    }
}
