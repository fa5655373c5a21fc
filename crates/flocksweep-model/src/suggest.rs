//! "Did you mean …?": the known name nearest to a mistyped one, for every front end that
//! refuses an unknown name (spec keys, Python keywords, plot flags), so that they all suggest
//! alike and as clap does for flags.

/// The least Jaro–Winkler similarity (of the lower-cased names) at which a known name is
/// offered; clap offers a flag from 0.7 of plain Jaro, and Jaro–Winkler weighs a shared
/// prefix more, so that `t_ned` finds `t_end` and `noize` finds `noise`.
const MIN_SIMILARITY: f64 = 0.8;

/// The known name nearest to `word`: the one that differs only in case, else the most similar
/// one above [`MIN_SIMILARITY`] (the first of equals, in the order given). `None` when nothing
/// is near.
pub fn nearest<'a>(word: &str, known: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let lower = word.to_lowercase();
    let mut best: Option<(&'a str, f64)> = None;
    for name in known {
        let candidate = name.to_lowercase();
        if candidate == lower {
            return Some(name);
        }
        let score = strsim::jaro_winkler(&lower, &candidate);
        if score >= MIN_SIMILARITY && best.is_none_or(|(_, s)| score > s) {
            best = Some((name, score));
        }
    }
    best.map(|(name, _)| name)
}

/// `"; did you mean `t_end`?"` for the name nearest to `word`, or nothing: the tail every
/// "unknown name" message appends, before its list of known names.
pub fn did_you_mean<'a>(word: &str, known: impl IntoIterator<Item = &'a str>) -> String {
    nearest(word, known).map_or_else(String::new, |name| format!("; did you mean `{name}`?"))
}

/// The "did you mean" of a serde message that refuses a name ("unknown field `relizations`,
/// expected one of `version`, `name`, …", or "unknown variant …"): the known name nearest to
/// the refused one, among those the message lists; nothing for any other message.
pub fn in_serde_message(message: &str) -> String {
    let Some(rest) = ["unknown field `", "unknown variant `"]
        .iter()
        .find_map(|lead| message.split_once(lead).map(|(_, rest)| rest))
    else {
        return String::new();
    };
    let Some((word, listed)) = rest.split_once('`') else {
        return String::new();
    };
    // The listed names are every other backtick-delimited span of what follows.
    let listed = listed.lines().next().unwrap_or("");
    let known: Vec<&str> = listed.split('`').skip(1).step_by(2).collect();
    did_you_mean(word, known)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::PARAM_NAMES;

    #[test]
    fn typos_of_parameters_find_them_and_strangers_find_nothing() {
        let known = || PARAM_NAMES.iter().copied();
        for (typo, want) in [
            ("t_ned", Some("t_end")),
            ("K", Some("k")),
            ("noize", Some("noise")),
            ("realisation", None),
            ("N_AGENTS", None),
            ("xyz", None),
        ] {
            assert_eq!(nearest(typo, known()), want, "{typo}");
        }
        assert_eq!(did_you_mean("t_ned", known()), "; did you mean `t_end`?");
        assert_eq!(did_you_mean("xyz", known()), "");
    }

    #[test]
    fn serde_messages_suggest_among_the_names_they_list() {
        let field = "unknown field `relizations`, expected one of `version`, `name`, \
                     `realizations`, `seeding`";
        assert_eq!(in_serde_message(field), "; did you mean `realizations`?");
        let variant = "unknown variant `comon`, expected `common` or `independent`";
        assert_eq!(in_serde_message(variant), "; did you mean `common`?");
        assert_eq!(in_serde_message("unknown field `zzz`, expected `a`"), "");
        assert_eq!(in_serde_message("invalid type: string"), "");
    }
}
