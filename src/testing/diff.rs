//! A line diff of two texts in unified form, for reporting a changed shader or layout.

/// The lines that differ between `old` and `new` as unified-diff hunks (`@@ -a,n +b,m @@`,
/// `-` old, `+` new, `context` unchanged lines around each change), at most `max_lines` lines
/// (a final line says how many were left out). Empty when the texts have equal lines.
pub fn text_diff(old: &str, new: &str, context: usize, max_lines: usize) -> String {
    let a: Vec<&str> = old.lines().collect();
    let b: Vec<&str> = new.lines().collect();
    // Common prefix and suffix first: an edit usually touches a few lines of a long module, and
    // the quadratic table is then only as large as the changed middle.
    let prefix = a.iter().zip(&b).take_while(|(x, y)| x == y).count();
    let suffix = a[prefix..]
        .iter()
        .rev()
        .zip(b[prefix..].iter().rev())
        .take_while(|(x, y)| x == y)
        .count();
    let (am, bm) = (&a[prefix..a.len() - suffix], &b[prefix..b.len() - suffix]);
    // (tag, old index, new index) per line of the edit script.
    let mut script: Vec<(char, usize, usize)> = (0..prefix).map(|i| (' ', i, i)).collect();
    if am.len() * bm.len() <= 4_000_000 {
        // Longest common subsequence, from the back so the script reads forwards.
        let (n, m) = (am.len(), bm.len());
        let mut lcs = vec![0u32; (n + 1) * (m + 1)];
        for i in (0..n).rev() {
            for j in (0..m).rev() {
                lcs[i * (m + 1) + j] = if am[i] == bm[j] {
                    lcs[(i + 1) * (m + 1) + j + 1] + 1
                } else {
                    lcs[(i + 1) * (m + 1) + j].max(lcs[i * (m + 1) + j + 1])
                };
            }
        }
        let (mut i, mut j) = (0, 0);
        while i < n || j < m {
            if i < n && j < m && am[i] == bm[j] {
                script.push((' ', prefix + i, prefix + j));
                i += 1;
                j += 1;
            } else if i < n && (j == m || lcs[(i + 1) * (m + 1) + j] >= lcs[i * (m + 1) + j + 1]) {
                // Removals before additions, as unified diffs print them.
                script.push(('-', prefix + i, prefix + j));
                i += 1;
            } else {
                script.push(('+', prefix + i, prefix + j));
                j += 1;
            }
        }
    } else {
        // Too large to align: the whole middle as removed then added.
        script.extend((0..am.len()).map(|i| ('-', prefix + i, prefix)));
        script.extend((0..bm.len()).map(|j| ('+', prefix + am.len(), prefix + j)));
    }
    let (old_end, new_end) = (a.len() - suffix, b.len() - suffix);
    script.extend((0..suffix).map(|k| (' ', old_end + k, new_end + k)));

    let changed: Vec<usize> = (0..script.len()).filter(|&k| script[k].0 != ' ').collect();
    let mut out = Vec::new();
    let mut k = 0;
    while k < changed.len() {
        let start = changed[k].saturating_sub(context);
        let mut end = changed[k];
        // Merge changes whose contexts touch into one hunk.
        while k + 1 < changed.len() && changed[k + 1] <= end + 2 * context + 1 {
            k += 1;
            end = changed[k];
        }
        let end = (end + context + 1).min(script.len());
        let hunk = &script[start..end];
        let old_lines = hunk.iter().filter(|l| l.0 != '+').count();
        let new_lines = hunk.iter().filter(|l| l.0 != '-').count();
        out.push(format!(
            "@@ -{},{old_lines} +{},{new_lines} @@",
            hunk[0].1 + 1,
            hunk[0].2 + 1
        ));
        for &(tag, i, j) in hunk {
            let line = if tag == '+' { b[j] } else { a[i] };
            out.push(format!("{tag}{line}"));
        }
        k += 1;
    }
    if out.len() > max_lines {
        let left = out.len() - max_lines;
        out.truncate(max_lines);
        out.push(format!("... {left} more diff lines"));
    }
    out.join("\n")
}

#[cfg(test)]
mod tests {
    use super::text_diff;

    #[test]
    fn one_changed_line_is_one_hunk_with_context() {
        let old = "a\nb\nc\nd\ne\nf\ng\n";
        let new = "a\nb\nc\nD\ne\nf\ng\n";
        assert_eq!(text_diff(old, new, 1, 100), "@@ -3,3 +3,3 @@\n c\n-d\n+D\n e");
        assert_eq!(text_diff(old, old, 1, 100), "");
    }

    #[test]
    fn insertions_deletions_and_the_line_cap() {
        let old = "1\n2\n3\n4\n5\n6\n7\n8\n9\n";
        let new = "1\nx\n2\n3\n4\n5\n6\n8\n9\n";
        assert_eq!(text_diff(old, new, 0, 100), "@@ -2,0 +2,1 @@\n+x\n@@ -7,1 +8,0 @@\n-7");
        assert_eq!(text_diff(old, new, 0, 2), "@@ -2,0 +2,1 @@\n+x\n... 2 more diff lines");
    }
}
