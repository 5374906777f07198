//! The labs' own tests' harness: a typical mistake, and the law that every mistake fails
//! some check with a diagnosis naming it. Each lesson's `lab.rs` feeds its lab's mistakes.

use crate::labs::check::{Outcome, Property, check_all};

/// A typical mistake: what it is, the words its diagnosis must contain, and the wrong version.
pub(crate) struct Mistake<T: ?Sized> {
    what: &'static str,
    words: &'static [&'static str],
    imp: Box<T>,
}

pub(crate) fn mistake<T: ?Sized>(
    what: &'static str,
    words: &'static [&'static str],
    imp: Box<T>,
) -> Mistake<T> {
    Mistake { what, words, imp }
}

/// Every mistake fails some check, and the diagnoses of its failed checks, together, contain
/// every one of its words.
pub(crate) fn all_caught<T: ?Sized>(properties: Vec<Property<T>>, mistakes: Vec<Mistake<T>>) {
    assert!(mistakes.len() >= 5, "at least five mistakes per lab");
    let mut problems = Vec::new();
    for m in &mistakes {
        let results = check_all(&properties, &*m.imp);
        let reports: Vec<String> = results
            .iter()
            .filter(|r| matches!(r.outcome, Outcome::Failed(_)))
            .map(|r| r.report(Some("src/lib.rs, Student")))
            .collect();
        println!("== {}\n{}\n", m.what, reports.join("\n"));
        if reports.is_empty() {
            problems.push(format!("{}: passed every check", m.what));
            continue;
        }
        let all = reports.join("\n");
        let missing: Vec<&&str> = m.words.iter().filter(|w| !all.contains(**w)).collect();
        if !missing.is_empty() {
            problems.push(format!("{}: no diagnosis says {missing:?}", m.what));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
