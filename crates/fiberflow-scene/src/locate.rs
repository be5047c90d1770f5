//! Finding the line of a key in TOML text, so that range errors found after parsing still point
//! at the offending line. Uses toml_edit's spans; a key that is absent falls back to its parent.

use crate::Seg;
use toml_edit::{ImDocument, Item, Table, Value};

/// 1-based (line, column) of byte offset `pos` in `text`.
pub fn line_col(text: &str, pos: usize) -> (usize, usize) {
    let mut pos = pos.min(text.len());
    while !text.is_char_boundary(pos) {
        pos -= 1;
    }
    let before = &text[..pos];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

#[derive(Clone, Copy)]
enum Node<'a> {
    Item(&'a Item),
    Table(&'a Table),
    Value(&'a Value),
}

/// The line and column where `path` is written (or the nearest enclosing key that is).
pub fn line_of(text: &str, path: &[Seg]) -> Option<(usize, usize)> {
    let doc = ImDocument::parse(text).ok()?;
    let mut best: Option<usize> = None;
    let mut node = Node::Table(doc.as_table());
    for seg in path {
        let (next, span) = match (node, seg) {
            (Node::Table(t), Seg::Key(k)) | (Node::Item(Item::Table(t)), Seg::Key(k)) => match t.get_key_value(k) {
                Some((key, it)) => (Node::Item(it), key.span()),
                None => break,
            },
            (Node::Item(Item::ArrayOfTables(a)), Seg::Index(i)) => match a.get(*i) {
                Some(t) => (Node::Table(t), t.span()),
                None => break,
            },
            (Node::Item(Item::Value(v)), s) | (Node::Value(v), s) => match (v, s) {
                (Value::InlineTable(t), Seg::Key(k)) => match t.get_key_value(k) {
                    Some((key, it)) => (Node::Item(it), key.span()),
                    None => break,
                },
                (Value::Array(a), Seg::Index(i)) => match a.get(*i) {
                    Some(v) => (Node::Value(v), v.span()),
                    None => break,
                },
                _ => break,
            },
            _ => break,
        };
        if let Some(s) = span {
            best = Some(s.start);
        }
        node = next;
    }
    best.map(|p| line_col(text, p))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parse_path;

    #[test]
    fn keys_in_tables_inline_tables_and_arrays_of_tables_are_found() {
        let t = "[domain]\nsize = [1, 1, 1]\n\n[boundaries]\nx_min = { type = \"inflow\", speed = 1 }\n\n[[fibers]]\ntype = \"strand\"\n\n[[fibers]]\ntype = \"grid\"\nparticles = 1\n";
        assert_eq!(line_of(t, &parse_path("domain.size")), Some((2, 1)));
        assert_eq!(line_of(t, &parse_path("boundaries.x_min.speed")), Some((5, 28)));
        assert_eq!(line_of(t, &parse_path("fibers[1].particles")), Some((12, 1)));
        // An absent key falls back to its parent.
        assert_eq!(line_of(t, &parse_path("domain.dx")).map(|p| p.0), Some(1));
    }
}
