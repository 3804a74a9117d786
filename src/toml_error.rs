//! A TOML error as people read it: `line N: message (`that line`)`, so a bad value
//! names its key, in every TOML file dtzoo reads (recipes, variants, registries).

/// `e`, an error of parsing `text`, with the line it points at.
pub fn describe(text: &str, e: &toml::de::Error) -> String {
    let Some(span) = e.span() else {
        return e.message().to_string();
    };
    let mut start = span.start.min(text.len());
    while !text.is_char_boundary(start) {
        start -= 1;
    }
    let line_no = text[..start].matches('\n').count() + 1;
    let line = text.lines().nth(line_no - 1).unwrap_or("").trim();
    format!("line {line_no}: {} (`{line}`)", e.message())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_the_line_of_the_error() {
        let text = "a = 1\nb = \n";
        let e = toml::from_str::<toml::Table>(text).unwrap_err();
        let d = describe(text, &e);
        assert!(d.starts_with("line 2: "), "{d}");
        assert!(d.ends_with("(`b =`)"), "{d}");
    }
}
