//! No absolute path of this machine in a response: every text the server sends (HTML, JSON,
//! SVG, plain-text errors) has each served folder's path replaced by its name as the index
//! shows it, and the replay cache's by [`CACHE_NAME`], whatever wrote it (a library's error
//! message, a spec that names its own folder). The pages name sweeps by their ids already;
//! this catches what they quote.

use std::borrow::Cow;
use std::path::PathBuf;
use std::sync::Arc;

use axum::body::Body;
use axum::extract::{Request, State};
use axum::http::header;
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use crate::error::ApiError;

/// What the replay cache's path becomes in a response.
pub(crate) const CACHE_NAME: &str = "[replay cache]";

/// How a body writes text: each needle is looked for as that body would write it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Form {
    /// As is (plain text, scripts).
    Plain,
    /// Escaped as maud escapes (HTML, SVG).
    Html,
    /// Inside a JSON string.
    Json,
}

impl Form {
    fn of(content_type: &str) -> Option<Form> {
        let ct = content_type.to_ascii_lowercase();
        if ct.starts_with("text/html") || ct.starts_with("image/svg+xml") {
            Some(Form::Html)
        } else if ct.starts_with("application/json") {
            Some(Form::Json)
        } else if ct.starts_with("text/") {
            Some(Form::Plain)
        } else {
            None
        }
    }

    fn write(self, text: &str) -> String {
        match self {
            Form::Plain => text.to_string(),
            Form::Html => maud::html! { (text) }.into_string(),
            Form::Json => {
                // A string is written in quotes: what is between them.
                let quoted = serde_json::to_string(text).unwrap_or_else(|_| "\"\"".into());
                quoted[1..quoted.len() - 1].to_string()
            }
        }
    }
}

/// The paths to hide and their names, longest first (so a path inside another is replaced
/// whole).
#[derive(Debug, Clone, Default)]
pub(crate) struct Redactor {
    paths: Vec<(String, String)>,
}

impl Redactor {
    /// Hides each path of `named` (a folder given, its absolute and its canonical forms) by
    /// its name. The root folder `/` is left alone.
    pub(crate) fn new(named: &[(PathBuf, String)]) -> Redactor {
        let mut paths: Vec<(String, String)> = Vec::new();
        for (path, name) in named {
            let mut forms = vec![path.clone()];
            forms.extend(std::path::absolute(path).ok());
            forms.extend(path.canonicalize().ok());
            for form in forms {
                let text = form.to_string_lossy().trim_end_matches('/').to_string();
                if form.is_absolute() && !text.is_empty() && !paths.iter().any(|p| p.0 == text) {
                    paths.push((text, name.clone()));
                }
            }
        }
        paths.sort_by(|a, b| b.0.len().cmp(&a.0.len()).then_with(|| a.0.cmp(&b.0)));
        Redactor { paths }
    }

    /// `text` with every path replaced, as a body of `form` writes it.
    fn apply<'a>(&self, text: &'a str, form: Form) -> Cow<'a, str> {
        let mut out = Cow::Borrowed(text);
        for (path, name) in &self.paths {
            let needle = form.write(path);
            if out.contains(&needle) {
                out = Cow::Owned(replace_whole(&out, &needle, &form.write(name)));
            }
        }
        out
    }

    /// `text` (plain) with every path replaced.
    #[cfg(test)]
    pub(crate) fn plain<'a>(&self, text: &'a str) -> Cow<'a, str> {
        self.apply(text, Form::Plain)
    }
}

/// Whether `c` continues a file name (so a match followed or preceded by it is part of
/// another name).
fn in_name(c: char) -> bool {
    c.is_alphanumeric() || "-_.~+@%".contains(c)
}

/// `text` with each `needle` that stands as a whole path (or a path's beginning) replaced.
fn replace_whole(text: &str, needle: &str, with: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(at) = rest.find(needle) {
        let before = rest[..at].chars().next_back().or(out.chars().next_back());
        let after = rest[at + needle.len()..].chars().next();
        out.push_str(&rest[..at]);
        let whole = !before.is_some_and(|c| in_name(c) || c == '/') && !after.is_some_and(in_name);
        out.push_str(if whole { with } else { needle });
        rest = &rest[at + needle.len()..];
    }
    out.push_str(rest);
    out
}

/// The middleware: every text body with the paths replaced.
pub(crate) async fn redact(
    State(redactor): State<Arc<Redactor>>,
    request: Request,
    next: Next,
) -> Response {
    let response = next.run(request).await;
    let form = response
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .and_then(Form::of);
    let Some(form) = form else {
        return response;
    };
    let (mut parts, body) = response.into_parts();
    let bytes = match axum::body::to_bytes(body, usize::MAX).await {
        Ok(b) => b,
        Err(e) => {
            return ApiError::internal(format!("cannot read a response: {e}")).into_response();
        }
    };
    let Ok(text) = std::str::from_utf8(&bytes) else {
        return Response::from_parts(parts, Body::from(bytes));
    };
    match redactor.apply(text, form) {
        Cow::Borrowed(_) => Response::from_parts(parts, Body::from(bytes)),
        Cow::Owned(text) => {
            parts.headers.remove(header::CONTENT_LENGTH);
            Response::from_parts(parts, Body::from(text))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_are_replaced_whole_in_each_form_and_longest_first() {
        let r = Redactor::new(&[
            (PathBuf::from("/srv/me/results"), "results".into()),
            (PathBuf::from("/srv/me/results/cache"), CACHE_NAME.into()),
        ]);
        assert_eq!(
            r.plain("/srv/me/results/a: no point 6; /srv/me/results/cache/x; /srv/me/results-old"),
            "results/a: no point 6; [replay cache]/x; /srv/me/results-old"
        );
        let html = Redactor::new(&[(PathBuf::from("/a&b/r"), "r&s".into())]);
        assert_eq!(
            html.apply("<p>/a&amp;b/r/x</p>", Form::Html),
            "<p>r&amp;s/x</p>"
        );
        let json = Redactor::new(&[(PathBuf::from("/a\"b/r"), "r".into())]);
        assert_eq!(
            json.apply(r#"{"e":"/a\"b/r: x"}"#, Form::Json),
            r#"{"e":"r: x"}"#
        );
        assert_eq!(
            r.plain("x/srv/me/results"),
            "x/srv/me/results",
            "inside another path"
        );
    }
}
