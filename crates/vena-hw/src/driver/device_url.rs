//! What the sensor and feed URLs share: parsing with the `url` crate (WHATWG URLs; `netft` and
//! `las` are non-special schemes, so the host is taken as written, without IDNA), and their
//! query, read as `name=value` pairs.

use std::borrow::Cow;

use percent_encoding::percent_decode_str;
use url::Url;

/// Parses `text` as a URL of `scheme` with an authority (`scheme://…`), without user, password
/// or fragment; else why not, in a few words.
///
/// The URL standard strips surrounding spaces and removes tabs and newlines anywhere; a URL
/// typed on a command line with any of them is more likely a mistake, so it is refused instead.
pub(super) fn parse(text: &str, scheme: &str) -> Result<Url, String> {
    if let Some(c) = text.chars().find(|c| c.is_whitespace() || c.is_control()) {
        return Err(format!("{c:?} in the URL"));
    }
    let url = Url::parse(text).map_err(|e| e.to_string())?;
    if url.scheme() != scheme {
        return Err(format!("the scheme is {:?}, not {scheme:?}", url.scheme()));
    }
    if !url.has_authority() {
        return Err(format!("no // after {scheme}:"));
    }
    if !url.username().is_empty() || url.password().is_some() {
        return Err("a user name has no place here".into());
    }
    if url.fragment().is_some() {
        return Err("a #fragment has no place here".into());
    }
    Ok(url)
}

/// The query's `name=value` pairs in order, percent-decoded (a name without `=` has an empty
/// value; empty pairs are skipped). Unlike an HTML form, `+` is a plus sign, not a space, so
/// `axial=+z` means what it says.
pub(super) fn query_pairs(url: &Url) -> impl Iterator<Item = (Cow<'_, str>, Cow<'_, str>)> {
    url.query()
        .unwrap_or_default()
        .split('&')
        .filter(|pair| !pair.is_empty())
        .map(|pair| {
            let (name, value) = pair.split_once('=').unwrap_or((pair, ""));
            (decode(name), decode(value))
        })
}

/// Percent-decoded text (invalid UTF-8 replaced: such a value is refused further on).
pub(super) fn decode(text: &str) -> Cow<'_, str> {
    percent_decode_str(text).decode_utf8_lossy()
}
