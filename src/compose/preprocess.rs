//! The template preprocessor: conditional lines, repeated blocks and `{{NAME}}` substitutions,
//! nothing else.

use std::collections::{BTreeMap, BTreeSet};

use super::Feature;

/// A mistake in a template (an internal error: templates ship with the library).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("templates/{file}:{line}: {message}")]
pub struct PreprocessError {
    /// The template file.
    pub file: String,
    /// The 1-based line.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

/// Expands `#repeat` blocks, keeps the lines whose `#if` conditions hold under `flags` and
/// substitutes `{{NAME}}`.
pub fn preprocess(
    file: &str,
    text: &str,
    flags: &BTreeSet<Feature>,
    vars: &BTreeMap<&str, String>,
) -> Result<String, PreprocessError> {
    let error = |line: usize, message: String| PreprocessError {
        file: file.to_string(),
        line,
        message,
    };
    let lines = expand_repeats(text, vars).map_err(|(line, m)| error(line, m))?;
    // Each open `#if`: (this branch is taken, the enclosing region is active).
    let mut stack: Vec<(bool, bool)> = Vec::new();
    let mut out = String::new();
    for (number, line, index_var) in &lines {
        let number = *number;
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
        } else if trimmed.starts_with('#') {
            return Err(error(number, format!("unknown directive `{trimmed}`")));
        } else if active {
            out.push_str(&substitute(line, vars, *index_var).map_err(|m| error(number, m))?);
            out.push('\n');
        }
    }
    if !stack.is_empty() {
        return Err(error(lines.len(), "unclosed #if".into()));
    }
    Ok(out)
}

/// The lines of `text` with every `#repeat COUNT` ... `#endrepeat` block written out `vars[COUNT]`
/// times: (line number, line, the index `{{I}}` stands for inside a block).
fn expand_repeats<'t>(
    text: &'t str,
    vars: &BTreeMap<&str, String>,
) -> Result<Vec<(usize, &'t str, Option<usize>)>, (usize, String)> {
    let mut out = Vec::new();
    let mut block: Option<(usize, usize, Vec<(usize, &str)>)> = None;
    for (index, line) in text.lines().enumerate() {
        let number = index + 1;
        let trimmed = line.trim();
        if let Some(name) = trimmed.strip_prefix("#repeat ") {
            if block.is_some() {
                return Err((number, "nested #repeat".into()));
            }
            let count = vars
                .get(name.trim())
                .ok_or_else(|| (number, format!("no value for #repeat count {}", name.trim())))?;
            let count = count.parse::<usize>().map_err(|_| {
                (
                    number,
                    format!("#repeat count {} is `{count}`, not a number", name.trim()),
                )
            })?;
            block = Some((number, count, Vec::new()));
        } else if trimmed == "#endrepeat" {
            let (_, count, body) = block
                .take()
                .ok_or_else(|| (number, "#endrepeat without #repeat".to_string()))?;
            for i in 0..count {
                out.extend(body.iter().map(|&(n, l)| (n, l, Some(i))));
            }
        } else if let Some((_, _, body)) = &mut block {
            body.push((number, line));
        } else {
            out.push((number, line, None));
        }
    }
    if let Some((number, _, _)) = block {
        return Err((number, "unclosed #repeat".into()));
    }
    Ok(out)
}

/// `A`, `!A`, `A && B && ...` or `A || B || ...` (no mixing, no parentheses); every name must
/// be a [`Feature`].
fn evaluate(condition: &str, flags: &BTreeSet<Feature>) -> Result<bool, String> {
    let term = |t: &str| -> Result<bool, String> {
        let t = t.trim();
        let (negated, name) = match t.strip_prefix('!') {
            Some(name) => (true, name.trim()),
            None => (false, t),
        };
        let feature =
            Feature::from_name(name).ok_or_else(|| format!("unknown feature `{name}` in `#if {condition}`"))?;
        Ok(flags.contains(&feature) != negated)
    };
    let terms = |separator: &str| -> Result<Vec<bool>, String> { condition.split(separator).map(term).collect() };
    match (condition.contains("&&"), condition.contains("||")) {
        (true, true) => Err(format!("mixed && and || in `{condition}`")),
        (true, false) => Ok(terms("&&")?.into_iter().all(|b| b)),
        (false, true) => Ok(terms("||")?.into_iter().any(|b| b)),
        (false, false) => term(condition),
    }
}

fn substitute(line: &str, vars: &BTreeMap<&str, String>, index: Option<usize>) -> Result<String, String> {
    let mut out = String::new();
    let mut rest = line;
    while let Some(start) = rest.find("{{") {
        out.push_str(&rest[..start]);
        let after = &rest[start + 2..];
        let end = after.find("}}").ok_or_else(|| "unclosed {{".to_string())?;
        let name = &after[..end];
        match (name, index) {
            ("I", Some(i)) => out.push_str(&i.to_string()),
            ("I", None) => return Err("{{I}} outside #repeat".into()),
            _ => out.push_str(vars.get(name).ok_or_else(|| format!("no value for {{{{{name}}}}}"))?),
        }
        rest = &after[end + 2..];
    }
    out.push_str(rest);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(text: &str, flags: &[Feature]) -> Result<String, PreprocessError> {
        let flags: BTreeSet<Feature> = flags.iter().copied().collect();
        let mut vars = BTreeMap::new();
        vars.insert("X", "42".to_string());
        vars.insert("N", "3".to_string());
        preprocess("t.wgsl", text, &flags, &vars)
    }

    #[test]
    fn conditions_nest_and_substitute() {
        let (a, b) = (Feature::Lit, Feature::Reflections);
        let text = "a\n#if LIT\nb {{X}}\n#if REFLECTIONS\nc\n#else\nd\n#endif\n#else\ne\n#endif\n#if !LIT || REFLECTIONS\nf\n#endif\n";
        assert_eq!(run(text, &[a]).unwrap(), "a\nb 42\nd\n");
        assert_eq!(run(text, &[a, b]).unwrap(), "a\nb 42\nc\nf\n");
        assert_eq!(run(text, &[]).unwrap(), "a\ne\nf\n");
    }

    #[test]
    fn repeat_writes_the_body_per_index() {
        let text = "#repeat N\n#if LIT\nx{{I}} {{X}}\n#endif\n#endrepeat\nend\n";
        assert_eq!(run(text, &[Feature::Lit]).unwrap(), "x0 42\nx1 42\nx2 42\nend\n");
        assert_eq!(run(text, &[]).unwrap(), "end\n");
    }

    #[test]
    fn mistakes_are_errors() {
        for text in [
            "#if LIT\n",
            "#endif\n",
            "{{NOPE}}\n",
            "#if LIT && LIT || LIT\n#endif\n",
            "{{I}}\n",
            "#repeat N\nx\n",
            "#repeat X2\n#endrepeat\n",
            "#ifdef LIT\n",
        ] {
            assert!(run(text, &[]).is_err(), "{text:?} should be an error");
        }
    }

    #[test]
    fn unknown_feature_names_are_errors_not_false() {
        let error = run("#if LITT\nx\n#endif\n", &[]).unwrap_err();
        assert_eq!(error.line, 1);
        assert!(error.message.contains("unknown feature `LITT`"), "{error}");
        assert!(run("#if !NOT_A_FEATURE\nx\n#endif\n", &[]).is_err());
        assert!(run("#if LIT || NOPE\nx\n#endif\n", &[Feature::Lit]).is_err());
    }
}
