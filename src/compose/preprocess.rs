//! The template preprocessor: conditional lines and `{{NAME}}` substitutions, nothing else.

use std::collections::{BTreeMap, BTreeSet};

/// A mistake in a template (an internal error: templates ship with the library).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("templates/{file}:{line}: {message}")]
pub struct PreprocessError {
    pub file: String,
    pub line: usize,
    pub message: String,
}

/// Keeps the lines whose `#if` conditions hold under `flags` and substitutes `{{NAME}}`.
pub fn preprocess(
    file: &str,
    text: &str,
    flags: &BTreeSet<&str>,
    vars: &BTreeMap<&str, String>,
) -> Result<String, PreprocessError> {
    let error = |line: usize, message: String| PreprocessError {
        file: file.to_string(),
        line,
        message,
    };
    // Each open `#if`: (this branch is taken, the enclosing region is active).
    let mut stack: Vec<(bool, bool)> = Vec::new();
    let mut out = String::new();
    for (index, line) in text.lines().enumerate() {
        let number = index + 1;
        let trimmed = line.trim();
        let active = stack.last().is_none_or(|&(taken, outer)| taken && outer);
        if let Some(condition) = trimmed.strip_prefix("#if ") {
            stack.push((evaluate(condition, flags).map_err(|m| error(number, m))?, active));
        } else if trimmed == "#else" {
            let top = stack
                .last_mut()
                .ok_or_else(|| error(number, "#else without #if".into()))?;
            top.0 = !top.0;
        } else if trimmed == "#endif" {
            stack.pop().ok_or_else(|| error(number, "#endif without #if".into()))?;
        } else if active {
            out.push_str(&substitute(line, vars).map_err(|m| error(number, m))?);
            out.push('\n');
        }
    }
    if !stack.is_empty() {
        return Err(error(text.lines().count(), "unclosed #if".into()));
    }
    Ok(out)
}

/// `A`, `!A`, `A && B && ...` or `A || B || ...` (no mixing, no parentheses).
fn evaluate(condition: &str, flags: &BTreeSet<&str>) -> Result<bool, String> {
    let term = |t: &str| {
        let t = t.trim();
        match t.strip_prefix('!') {
            Some(name) => !flags.contains(name.trim()),
            None => flags.contains(t),
        }
    };
    match (condition.contains("&&"), condition.contains("||")) {
        (true, true) => Err(format!("mixed && and || in `{condition}`")),
        (true, false) => Ok(condition.split("&&").all(term)),
        (false, true) => Ok(condition.split("||").any(term)),
        (false, false) => Ok(term(condition)),
    }
}

fn substitute(line: &str, vars: &BTreeMap<&str, String>) -> Result<String, String> {
    let mut out = String::new();
    let mut rest = line;
    while let Some(start) = rest.find("{{") {
        out.push_str(&rest[..start]);
        let after = &rest[start + 2..];
        let end = after.find("}}").ok_or_else(|| "unclosed {{".to_string())?;
        let name = &after[..end];
        out.push_str(vars.get(name).ok_or_else(|| format!("no value for {{{{{name}}}}}"))?);
        rest = &after[end + 2..];
    }
    out.push_str(rest);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(text: &str, flags: &[&str], expect: &str) {
        let flags: BTreeSet<&str> = flags.iter().copied().collect();
        let mut vars = BTreeMap::new();
        vars.insert("X", "42".to_string());
        assert_eq!(preprocess("t.wgsl", text, &flags, &vars).unwrap(), expect);
    }

    #[test]
    fn conditions_nest_and_substitute() {
        let text = "a\n#if A\nb {{X}}\n#if B\nc\n#else\nd\n#endif\n#else\ne\n#endif\n#if !A || B\nf\n#endif\n";
        check(text, &["A"], "a\nb 42\nd\n");
        check(text, &["A", "B"], "a\nb 42\nc\nf\n");
        check(text, &[], "a\ne\nf\n");
    }

    #[test]
    fn mistakes_are_errors() {
        let flags = BTreeSet::new();
        let vars = BTreeMap::new();
        assert!(preprocess("t", "#if A\n", &flags, &vars).is_err());
        assert!(preprocess("t", "#endif\n", &flags, &vars).is_err());
        assert!(preprocess("t", "{{NOPE}}\n", &flags, &vars).is_err());
        assert!(preprocess("t", "#if A && B || C\n#endif\n", &flags, &vars).is_err());
    }
}
