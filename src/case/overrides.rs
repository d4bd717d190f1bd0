//! `--set key=value` overrides, applied to the case's TOML table by dotted path, and
//! TOML syntax errors with their line.

use super::CaseError;

pub(super) fn syntax_error(file: &str, text: &str, e: &toml::de::Error) -> CaseError {
    let line = e.span().map(|s| super::line_of(text, s.start)).unwrap_or(1);
    CaseError::Syntax {
        file: file.into(),
        line,
        reason: super::shape::cut(&e.message().trim().replace("\n", " "), 300),
    }
}

/// Apply one `key=value` override (the value parsed as TOML, a bare word as a string).
/// Whether one of `overrides` (`key=value`) set case key `key`, or a table above it
/// (`flight` for `flight.reduced_frequency`), or the list it indexes.
pub fn set_by_overrides(overrides: &[String], key: &str) -> bool {
    override_keys(overrides).any(|k| key == k || below(key, k))
}

/// Whether one of `overrides` set a key under case key `key` (`morphing.twist3.amplitude_deg`
/// under `morphing.twist3`).
pub(super) fn overrides_under(overrides: &[String], key: &str) -> bool {
    override_keys(overrides).any(|k| below(k, key))
}

/// The keys `overrides` (`key=value`) set.
fn override_keys(overrides: &[String]) -> impl Iterator<Item = &str> {
    overrides.iter().filter_map(|o| o.split_once('=')).map(|(k, _)| k.trim())
}

/// Whether dotted key `key` lies under `table` (a field of it, or an element of it).
fn below(key: &str, table: &str) -> bool {
    key.strip_prefix(table).is_some_and(|rest| rest.starts_with('.') || rest.starts_with('['))
}

pub(super) fn apply_override(table: &mut toml::Table, spec: &str) -> Result<(), CaseError> {
    let bad = |key: &str, reason: &str| CaseError::invalid("--set", key, reason);
    let (key, raw) = spec.split_once('=').ok_or_else(|| bad(spec, "expected key=value"))?;
    let key = key.trim();
    if key.is_empty() {
        return Err(bad(spec, "expected key=value, with a key before the ="));
    }
    let value = parse_value(raw.trim()).map_err(|why| bad(key, &format!("`{raw}` is not a TOML value ({why})")))?;
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(bad(key, "empty key segment"));
    }
    let mut cur = table;
    for p in &parts[..parts.len() - 1] {
        let entry = cur.entry(p.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = entry.as_table_mut().ok_or_else(|| bad(key, &format!("`{p}` is not a table")))?;
    }
    cur.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}

/// `raw` as a TOML value, else TOML's reason.
fn parse_value(raw: &str) -> Result<toml::Value, String> {
    let parsed: Result<toml::Table, _> = toml::from_str(&format!("v = {raw}"));
    match parsed {
        Ok(mut t) => t.remove("v").ok_or_else(|| "no value".to_string()),
        // A bare word is a string (`--set loads.power=force`); what starts like a number
        // and is not one TOML can hold (`18446744073709551615`, `1e400`) is an error.
        Err(_)
            if raw.chars().next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
                && raw.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') =>
        {
            Ok(toml::Value::String(raw.to_string()))
        }
        // TOML's integers are 64-bit; its own words for a longer one are serde's.
        Err(_)
            if !raw.trim_start_matches(['+', '-']).is_empty()
                && raw.trim_start_matches(['+', '-']).chars().all(|c| c.is_ascii_digit() || c == '_') =>
        {
            Err(format!("an integer beyond TOML's range, ±{}", i64::MAX))
        }
        Err(e) => Err(e.message().trim().replace('\n', " ")),
    }
}

#[cfg(test)]
mod tests {
    use super::parse_value;

    /// A value TOML cannot hold says why, in TOML's words or, for an integer past
    /// 64 bits, in ours (TOML's are serde's "invalid type: integer … as i128").
    #[test]
    fn a_value_toml_cannot_hold_says_why() {
        for (raw, why) in [
            ("99999999999999999999", "an integer beyond TOML's range, ±9223372036854775807"),
            ("-99999999999999999999", "an integer beyond TOML's range"),
            ("1e400", "overflowed"),
            ("[1,", "unclosed array"),
        ] {
            let e = parse_value(raw).expect_err(raw);
            assert!(e.contains(why), "{raw}: {e}");
        }
        assert_eq!(parse_value("force"), Ok(toml::Value::String("force".into())));
        assert_eq!(parse_value("9223372036854775807"), Ok(toml::Value::Integer(i64::MAX)));
    }
}
