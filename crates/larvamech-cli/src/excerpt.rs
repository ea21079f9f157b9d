//! The source shown under an error: the lines around the error, with any long line cut to a
//! window around the error column, so that a config holding a multi-megabyte array gives a
//! message of a few lines, not the whole array. Every error that quotes a file goes through
//! [`source`]; every value echoed into a message goes through [`shorten`].

use miette::{NamedSource, SourceSpan};

/// The most characters of one line shown around an error.
const WINDOW: usize = 160;

/// `text` cut to at most about `max` characters, with the length of what was left out.
pub fn shorten(text: &str, max: usize) -> String {
    let count = text.chars().count();
    if count <= max {
        return text.to_string();
    }
    let head: String = text.chars().take(max).collect();
    format!("{head}… ({} more characters)", count - max)
}

/// The source to attach to an error at `span` of `text` (a file called `name`), and the span
/// within it. Short lines are kept as they are; a long line is cut to [`WINDOW`] characters
/// around the span. Lines before the shown ones are kept as empty lines, so that line numbers
/// stay those of the file.
pub fn source(
    name: &str,
    text: &str,
    span: Option<SourceSpan>,
) -> (NamedSource<String>, Option<SourceSpan>) {
    let Some(span) = span else {
        // No span: nothing of the text would be shown; keep only its first line, cut.
        let first = text.lines().next().unwrap_or("");
        return (NamedSource::new(name, cut_line(first, 0, 0).0), None);
    };
    let offset = floor_boundary(text, span.offset().min(text.len()));
    let line_start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let line_end = text[offset..].find('\n').map_or(text.len(), |i| offset + i);
    let prev_start = if line_start == 0 {
        0
    } else {
        text[..line_start - 1].rfind('\n').map_or(0, |i| i + 1)
    };
    let next_end = if line_end >= text.len() {
        line_end
    } else {
        text[line_end + 1..]
            .find('\n')
            .map_or(text.len(), |i| line_end + 1 + i)
    };
    let mut out = "\n".repeat(text[..prev_start].matches('\n').count());
    if prev_start < line_start {
        out.push_str(&cut_line(&text[prev_start..line_start - 1], 0, 0).0);
        out.push('\n');
    }
    let line = &text[line_start..line_end];
    let col = offset - line_start;
    let len = span.len().min(line.len() - col);
    let (shown, new_col, new_len) = cut_line(line, col, len);
    let at = out.len() + new_col;
    out.push_str(&shown);
    if line_end < next_end {
        out.push('\n');
        out.push_str(&cut_line(&text[line_end + 1..next_end], 0, 0).0);
    }
    (
        NamedSource::new(name, out),
        Some(SourceSpan::from((at, new_len))),
    )
}

/// `line` cut to a window around `[col, col + len)`, with the position of the span in the cut
/// line: (text, column, length).
fn cut_line(line: &str, col: usize, len: usize) -> (String, usize, usize) {
    if line.len() <= WINDOW {
        return (line.to_string(), col, len);
    }
    let from = floor_boundary(line, col.saturating_sub(WINDOW / 2));
    let to = floor_boundary(
        line,
        (col + len.min(WINDOW / 2))
            .saturating_add(WINDOW / 2)
            .min(line.len()),
    );
    let mut shown = String::new();
    if from > 0 {
        shown.push('…');
    }
    let new_col = shown.len() + (col - from);
    shown.push_str(&line[from..to]);
    if to < line.len() {
        shown.push('…');
    }
    let new_len = len.min(to.saturating_sub(col));
    (shown, new_col, new_len)
}

/// The largest char boundary of `s` at or before `i`.
fn floor_boundary(s: &str, mut i: usize) -> usize {
    i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

#[cfg(test)]
mod tests {
    use super::*;
    use miette::SourceCode;

    #[test]
    fn a_long_line_is_cut_around_the_error_and_the_span_still_points_at_it() {
        let long: String = (0..200_000).map(|i| format!("{i}.0, ")).collect();
        let text = format!("[initial]\nx = [{long}\"bad\", 1.0]\n[run]\n");
        let at = text.find("\"bad\"").unwrap();
        let (src, span) = source("c.toml", &text, Some(SourceSpan::from((at, 5))));
        let span = span.unwrap();
        let shown = src.read_span(&span, 0, 0).unwrap();
        assert_eq!(std::str::from_utf8(shown.data()).unwrap(), "\"bad\"");
        assert_eq!(shown.line(), 1, "line numbers are the file's");
        assert!(src.inner().len() < 3 * WINDOW, "{}", src.inner().len());
    }

    #[test]
    fn short_lines_are_kept_whole() {
        let text = "[run]\ndt = -1\nt_end = 2\n";
        let at = text.find("-1").unwrap();
        let (src, span) = source("c.toml", text, Some(SourceSpan::from((at, 2))));
        assert_eq!(src.inner(), "[run]\ndt = -1\nt_end = 2");
        assert_eq!(span.unwrap().offset(), at);
    }

    #[test]
    fn shorten_says_how_much_was_left_out() {
        assert_eq!(shorten("abcdef", 3), "abc… (3 more characters)");
        assert_eq!(shorten("abc", 3), "abc");
    }
}
