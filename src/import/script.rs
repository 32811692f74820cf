//! BehaviorTree.CPP v4 scripts (the values of `_skipIf`, `_onSuccess`, …)
//! as far as the import reads them: a precondition is translated only when
//! its script is a single boolean expression whose operators mean in ctbt
//! what they mean in BT.CPP; its names are then checked against the
//! design's states and params by the spec validator, like any condition.

/// The reason a script is not a plain expression, or `None`.
fn not_an_expression(script: &str) -> Option<&'static str> {
    let s = script.trim();
    if s.is_empty() {
        return Some("the script is empty");
    }
    let b = s.as_bytes();
    for (i, &c) in b.iter().enumerate() {
        let next = b.get(i + 1).copied();
        let prev = if i > 0 { Some(b[i - 1]) } else { None };
        let reason = match c {
            b'\'' | b'"' => "it uses a string literal; ctbt's states are numbers",
            b';' => "it has several statements",
            b'?' | b':' if next == Some(b'=') => "it assigns a blackboard entry",
            b'?' | b':' => "it uses the ternary `? :`; write it with `&&` and `||`",
            b'=' if !matches!(prev, Some(b'=' | b'!' | b'<' | b'>')) && next != Some(b'=') => {
                "it assigns a blackboard entry"
            }
            b'+' | b'-' | b'*' | b'/' if next == Some(b'=') => "it assigns a blackboard entry",
            b'.' if next == Some(b'.') => "it concatenates strings (`..`)",
            b'^' => "`^` is a bitwise xor in BT.CPP (a power in ctbt)",
            b'~' => "it uses the bitwise `~`",
            b'&' if next != Some(b'&') && prev != Some(b'&') => "it uses the bitwise `&`",
            b'|' if next != Some(b'|') && prev != Some(b'|') => "it uses the bitwise `|`",
            b'0' if matches!(next, Some(b'x' | b'X'))
                && !prev.is_some_and(|p| p.is_ascii_alphanumeric() || p == b'_') =>
            {
                "it uses a hexadecimal number"
            }
            _ => continue,
        };
        return Some(reason);
    }
    None
}

/// The script as ctbt expression text (parenthesised), or why it is not a
/// plain expression. BT.CPP's `&&`, `||`, `!`, comparisons, `+ - * /`
/// (in floating point, as BT.CPP computes them), numbers, `true` and
/// `false` are written the same in ctbt.
pub(super) fn as_expression(script: &str) -> Result<String, &'static str> {
    match not_an_expression(script) {
        Some(reason) => Err(reason),
        None => Ok(format!("({})", script.trim())),
    }
}

/// The names a script mentions (blackboard keys in BT.CPP), in order of
/// first use, without ctbt's reserved words.
pub(super) fn identifiers(script: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let chars: Vec<char> = script.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if c.is_ascii_digit() {
            // A number, exponent included (`1e5` is not a name `e5`).
            while i < chars.len() && (chars[i].is_ascii_alphanumeric() || chars[i] == '.') {
                i += 1;
            }
            continue;
        }
        if c.is_alphabetic() || c == '_' {
            let start = i;
            while i < chars.len() && (chars[i].is_alphanumeric() || chars[i] == '_') {
                i += 1;
            }
            let name: String = chars[start..i].iter().collect();
            let reserved = matches!(name.as_str(), "true" | "false" | "and" | "or" | "not");
            if !reserved && !out.contains(&name) {
                out.push(name);
            }
            continue;
        }
        i += 1;
    }
    out
}

/// The blackboard keys a script assigns (`key := …`, `key = …`, `key += …`).
pub(super) fn assigned_keys(script: &str) -> Vec<String> {
    let mut out = Vec::new();
    for statement in script.split(';') {
        let b = statement.as_bytes();
        let at = (0..b.len()).find(|&i| {
            let next = b.get(i + 1).copied();
            let prev = if i > 0 { Some(b[i - 1]) } else { None };
            b[i] == b'=' && next != Some(b'=') && !matches!(prev, Some(b'=' | b'!' | b'<' | b'>'))
        });
        if let Some(at) = at {
            let lhs = statement[..at].trim_end_matches([':', '+', '-', '*', '/']);
            if let Some(name) = identifiers(lhs).into_iter().next() {
                out.push(name);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expressions_and_refusals() {
        assert_eq!(
            as_expression(" battery < 0.2 && !docked "),
            Ok("(battery < 0.2 && !docked)".into())
        );
        assert!(as_expression("x >= 1 || y != 2").is_ok());
        assert_eq!(
            as_expression("done := true"),
            Err("it assigns a blackboard entry")
        );
        assert_eq!(as_expression("a = 1"), Err("it assigns a blackboard entry"));
        assert_eq!(
            as_expression("a += 1"),
            Err("it assigns a blackboard entry")
        );
        assert!(as_expression("a == 'x'").is_err());
        assert!(as_expression("a ^ b").is_err());
        assert!(as_expression("a & b").is_err());
        assert!(as_expression("a ? b : c").is_err());
        assert!(as_expression("0x10 > a").is_err());
        assert!(as_expression("x > 1; y > 2").is_err());
        assert!(as_expression("  ").is_err());
    }

    #[test]
    fn names_and_assignments() {
        assert_eq!(identifiers("bat < 1e-3 && !dock_2"), ["bat", "dock_2"]);
        assert_eq!(assigned_keys("a := 1; b += a; c == 2"), ["a", "b"]);
    }
}
