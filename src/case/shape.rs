//! The shape of a case file: a section given as something other than a table is an
//! error naming its key (serde would read `wing = [3]` as the fields in order), and
//! serde's messages in words a user reads.

use super::{Case, CaseError};

/// Every key that is a table in a complete case (the defaults written out) must be a
/// table in `input` too, at any depth.
pub(super) fn check(input: &toml::Table, file: &str) -> Result<(), CaseError> {
    static REFERENCE: std::sync::OnceLock<toml::Table> = std::sync::OnceLock::new();
    within(input, REFERENCE.get_or_init(reference), "", file)
}

/// A complete case as TOML: a minimal case with every default written out, and the
/// keys written only where set (`[biot_savart]`, `[view]`, the SLSQP tolerances,
/// `optimize.variables`) set, so that they are in it too (their values do not matter
/// here: only which keys are tables, and their names).
fn reference() -> toml::Table {
    const MIN: &str = "[wing]\naspect_ratio = 6.0\n[flight]\nreduced_frequency = 0.1\n\
                       [optimize]\nvariables = [\"x\"]\nftol_rel = 0.5\nxtol_rel = 0.5\n\
                       [biot_savart]\nmethod = \"tree\"\n[view]\nwake = \"cores\"\n";
    toml::from_str::<Case>(MIN).ok().and_then(|c| toml::Table::try_from(&c).ok()).unwrap_or_default()
}

fn within(input: &toml::Table, reference: &toml::Table, prefix: &str, file: &str) -> Result<(), CaseError> {
    for (key, value) in input {
        let path = if prefix.is_empty() { key.clone() } else { format!("{prefix}.{key}") };
        let Some(toml::Value::Table(expected)) = reference.get(key) else { continue };
        match value {
            toml::Value::Table(t) => within(t, expected, &path, file)?,
            other => {
                let keys: Vec<&str> = expected.keys().map(String::as_str).collect();
                let keys = if keys.is_empty() { String::new() } else { format!(" of keys {}", keys.join(", ")) };
                return Err(CaseError::invalid(
                    file,
                    &path,
                    &format!("must be a table{keys} ([{path}] or {key} = {{ ... }}), not {}", kind(other)),
                ));
            }
        }
    }
    Ok(())
}

/// What a TOML value is, in words.
fn kind(v: &toml::Value) -> &'static str {
    match v {
        toml::Value::String(_) => "a string",
        toml::Value::Integer(_) => "an integer",
        toml::Value::Float(_) => "a number",
        toml::Value::Boolean(_) => "a boolean",
        toml::Value::Datetime(_) => "a date",
        toml::Value::Array(_) => "an array",
        toml::Value::Table(_) => "a table",
    }
}

/// For a key of names (`loads.forces`) given something else (`3`, where serde says
/// only "invalid type: unit variant, expected string only"): the names it takes, found
/// by reading the case again with a name it does not take there.
pub(super) fn named_variants(mut table: toml::Table, key: &str, message: &str) -> Option<String> {
    if !message.contains("expected string only") {
        return None;
    }
    let (parents, last) = key.rsplit_once('.').map_or((None, key), |(p, l)| (Some(p), l));
    let mut at = &mut table;
    for part in parents.into_iter().flat_map(|p| p.split('.')) {
        at = at.get_mut(part)?.as_table_mut()?;
    }
    let given = kind(at.get(last)?);
    at.insert(last.to_string(), toml::Value::String("?".into()));
    let Err(e) = serde_path_to_error::deserialize::<_, Case>(toml::Value::Table(table)) else { return None };
    let again = e.inner().message().to_string();
    let names = again.split_once("expected ").filter(|_| again.contains("unknown variant"))?.1;
    Some(format!("must be one of {names}, not {given}"))
}

/// serde's message in a user's words: an untagged enum's "did not match any variant"
/// as the list of what is accepted; one line.
pub(super) fn plain(message: &str) -> String {
    let m = message.trim().replace('\n', " ");
    if m.contains("untagged enum CamberCode") {
        "must be \"flat\" or a NACA 4-digit code such as \"8312\" or 8312".into()
    } else if m.contains("untagged enum LimitCase") {
        "must be \"baseline\", \"none\" or a number".into()
    } else if let Some((got, want)) = wrong_type(&m) {
        format!("must be {want}, got {}", cut(got, 40))
    } else {
        // Quoted input (`unknown field `…``) cut, so the list of what is accepted stays.
        m.split('`')
            .enumerate()
            .map(|(i, part)| if i % 2 == 1 { cut(part, 40) } else { part.to_string() })
            .collect::<Vec<_>>()
            .join("`")
    }
}

/// serde's "invalid type: string \"six\", expected usize" (or "invalid value: integer
/// `-3`, …") as what was given and, in words, what the key takes; `None` for a type
/// serde names in words already.
fn wrong_type(m: &str) -> Option<(&str, &'static str)> {
    let rest = m.strip_prefix("invalid type: ").or_else(|| m.strip_prefix("invalid value: "))?;
    let (got, expected) = rest.rsplit_once(", expected ")?;
    let want = match expected {
        "usize" | "u64" | "u32" | "u16" | "u8" => "a whole number",
        "f64" | "f32" => "a number",
        "a boolean" => "true or false",
        _ => return None,
    };
    // serde's names of TOML's arrays and tables.
    let got = match got {
        "sequence" => "an array",
        "map" => "a table",
        other => other,
    };
    Some((got, want))
}

/// `s` cut to about `n` characters (with an ellipsis and the length when cut).
pub fn cut(s: &str, n: usize) -> String {
    if s.chars().count() <= n {
        return s.to_string();
    }
    let head: String = s.chars().take(n).collect();
    format!("{head}… ({} characters)", s.chars().count())
}

#[cfg(test)]
mod tests {
    use super::super::Case;

    const MIN: &str = "[wing]\naspect_ratio = 6\n[flight]\nreduced_frequency = 0.1\n";

    fn error(sets: &[&str]) -> String {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        Case::from_toml_str(MIN, "t.toml", &sets).expect_err("refused").to_string()
    }

    /// serde's type names (`usize`) in a user's words, and a missing section named
    /// as the key (its path is the root, ".").
    #[test]
    fn wrong_types_and_missing_sections_are_said_in_words() {
        assert_eq!(error(&["mesh.chordwise=-3"]), "t.toml: mesh.chordwise: must be a whole number, got integer `-3`");
        assert!(error(&["mesh.chordwise=6.5"]).ends_with("must be a whole number, got floating point `6.5`"));
        assert!(
            error(&["wing.aspect_ratio=\"six\""]).ends_with("wing.aspect_ratio: must be a number, got string \"six\"")
        );
        assert!(error(&["wake.free=1"]).ends_with("wake.free: must be true or false, got integer `1`"));
        assert!(error(&["mesh.chordwise=[4]"]).ends_with("mesh.chordwise: must be a whole number, got an array"));
        assert!(error(&["mesh.chordwise={a=1}"]).ends_with("got a table"));
        assert_eq!(error(&["=3"]), "--set: =3: expected key=value, with a key before the =");
        let e = Case::from_toml_str("", "empty.toml", &[]).expect_err("refused").to_string();
        assert!(e.starts_with("empty.toml: wing: missing: a case must give it"), "{e}");
        let e = Case::from_toml_str("[wing]\n[flight]\nreduced_frequency = 1\n", "w.toml", &[])
            .expect_err("no")
            .to_string();
        assert!(e.starts_with("w.toml: wing.aspect_ratio: missing"), "{e}");
    }

    #[test]
    fn a_section_as_an_array_is_refused_by_key() {
        let e = error(&["wing=[3]"]);
        assert!(e.contains("wing: must be a table") && e.contains("aspect_ratio"), "{e}");
        assert!(error(&["mesh=[3,4]"]).contains("mesh: must be a table"));
        assert!(error(&["morphing=[]"]).contains("morphing: must be a table"));
        assert!(error(&["morphing.twist1=5"]).contains("morphing.twist1: must be a table"));
        // The sections written out only where set, too.
        let e = error(&["biot_savart=[\"tree\", 0.5]"]);
        assert!(e.contains("biot_savart: must be a table") && e.contains("theta"), "{e}");
        let e = error(&["view=1"]);
        assert!(e.contains("view: must be a table") && e.contains("not an integer"), "{e}");
        // The key list names the keys written only where set.
        let e = error(&["optimize=1"]);
        assert!(["variables", "ftol_rel", "xtol_rel", "min_lift"].iter().all(|k| e.contains(k)), "{e}");
    }

    #[test]
    fn untagged_enums_say_what_they_accept() {
        let e = error(&["wing.camber=true"]);
        assert!(e.contains("NACA 4-digit") && !e.contains("untagged"), "{e}");
        let e = error(&["optimize.min_lift=true"]);
        assert!(e.contains("\"baseline\", \"none\" or a number") && !e.contains("untagged"), "{e}");
    }

    /// A key of names given a number says which names it takes.
    #[test]
    fn keys_of_names_say_their_names() {
        let e = error(&["loads.forces=3"]);
        assert!(e.contains("loads.forces: must be one of `paper` or `kutta_joukowski`, not an integer"), "{e}");
        let e = error(&["biot_savart.method=3.5"]);
        assert!(e.contains("biot_savart.method: must be one of") && e.contains("`auto`"), "{e}");
        assert!(e.contains("not a number") && !e.contains("unit variant"), "{e}");
    }

    #[test]
    fn long_keys_are_cut() {
        let key = format!("wing.{}", "x".repeat(100_000));
        let e = error(&[&format!("{key}=1")]);
        assert!(e.len() < 1000, "{} characters", e.len());
    }
}
