//! The mission-file parser: lines (with includes), macros, then blocks.

use std::collections::HashMap;
use std::path::Path;

use super::{Block, Entry, Location, Mission, MissionError};

/// Includes nest at most this deep (a file that includes itself is caught by it).
const MAX_INCLUDE_DEPTH: usize = 16;

/// The directives of MOOS-IvP's nsplug other than `#include` (`Expander::expandFile`).
const NSPLUG_DIRECTIVES: [&str; 6] = [
    "#define",
    "#ifdef",
    "#ifndef",
    "#elseifdef",
    "#else",
    "#endif",
];

/// The most text the macros may put into a file \[bytes\], all their expansions together: defines
/// that repeat one another double at each step, and thirty of them would make a gigabyte.
pub(super) const MAX_EXPANSION: usize = 16 << 20;

const NSPLUG_HINT: &str = "expand the mission with nsplug first (`nsplug meta.moos targ.moos VAR=value`); only #include FILE is understood here";

struct Line {
    at: Location,
    text: String,
}

fn syntax(at: &Location, message: impl Into<String>, hint: impl Into<String>) -> MissionError {
    MissionError::Syntax {
        at: at.clone(),
        message: message.into(),
        hint: hint.into(),
    }
}

/// Cuts a `//` comment that is not inside double quotes.
fn strip_comment(line: &str) -> &str {
    let bytes = line.as_bytes();
    let mut in_quotes = false;
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'"' => in_quotes = !in_quotes,
            b'/' if !in_quotes && bytes.get(i + 1) == Some(&b'/') => return &line[..i],
            _ => {}
        }
        i += 1;
    }
    line
}

/// Reads a mission (or included) file as text. Bytes that are not UTF-8 are an error at their
/// line, not a bare I/O error.
pub(super) fn read_text(path: &Path) -> Result<Result<String, MissionError>, std::io::Error> {
    let bytes = std::fs::read(path)?;
    Ok(String::from_utf8(bytes).map_err(|e| {
        let valid = e.utf8_error().valid_up_to();
        let bytes = e.as_bytes();
        let line = 1 + bytes[..valid].iter().filter(|&&b| b == b'\n').count();
        let col = 1 + valid
            - bytes[..valid]
                .iter()
                .rposition(|&b| b == b'\n')
                .map_or(0, |i| i + 1);
        syntax(
            &Location {
                file: path.to_path_buf(),
                line,
            },
            format!(
                "byte 0x{:02x} at column {col} is not UTF-8 text",
                bytes[valid]
            ),
            "save the file as UTF-8 (plain ASCII is UTF-8)",
        )
    }))
}

fn strip_prefix_ci<'a>(text: &'a str, prefix: &str) -> Option<&'a str> {
    let head = text.get(..prefix.len())?;
    head.eq_ignore_ascii_case(prefix)
        .then(|| &text[prefix.len()..])
}

fn collect_lines(
    text: &str,
    path: &Path,
    depth: usize,
    out: &mut Vec<Line>,
) -> Result<(), MissionError> {
    for (i, raw) in text.lines().enumerate() {
        let at = Location {
            file: path.to_path_buf(),
            line: i + 1,
        };
        let t = strip_comment(raw).trim();
        if t.is_empty() {
            continue;
        }
        if let Some(rest) = strip_prefix_ci(t, "#include") {
            let rest = rest.trim();
            if let Some((file, tag)) = rest.split_once(char::is_whitespace)
                && tag.trim().starts_with('<')
            {
                return Err(syntax(
                    &at,
                    format!(
                        "`#include {file} {}` includes the part of a file under a tag, as nsplug does",
                        tag.trim()
                    ),
                    NSPLUG_HINT,
                ));
            }
            let name = rest.trim_matches(|c| c == '"' || c == '<' || c == '>');
            if name.is_empty() {
                return Err(syntax(
                    &at,
                    "`#include` names no file",
                    "write #include \"other.moos\"",
                ));
            }
            if depth >= MAX_INCLUDE_DEPTH {
                return Err(syntax(
                    &at,
                    "includes nest too deep",
                    "a file probably includes itself",
                ));
            }
            let inc = path.parent().unwrap_or(Path::new(".")).join(name);
            let inc_text = read_text(&inc).map_err(|source| MissionError::Include {
                at: at.clone(),
                path: inc.clone(),
                source,
            })??;
            collect_lines(&inc_text, &inc, depth + 1, out)?;
            continue;
        }
        // Any other line that begins with `#` is read as the C++ MOOS reader reads it: `#` is
        // no comment in a mission file, so `#KEY = value` is the key `#KEY` (an app that does
        // not know it says so). nsplug's own directives are an error: the file is a template.
        let word = t.split_whitespace().next().unwrap_or(t);
        if strip_prefix_ci(t, "<tag>").is_some() {
            return Err(syntax(
                &at,
                format!("`{word}` marks a part of an nsplug plug file: this file is a template"),
                NSPLUG_HINT,
            ));
        }
        if NSPLUG_DIRECTIVES
            .iter()
            .any(|d| d.eq_ignore_ascii_case(word))
        {
            return Err(syntax(
                &at,
                format!("`{word}` is an nsplug directive: this file is a template"),
                NSPLUG_HINT,
            ));
        }
        out.push(Line {
            at,
            text: t.to_string(),
        });
    }
    Ok(())
}

/// Expands every `${NAME}` from the defines, else from `env`, taking what it inserts from
/// `budget` (the rest of [`MAX_EXPANSION`]).
fn expand(
    text: &str,
    at: &Location,
    defines: &HashMap<String, String>,
    env: &dyn Fn(&str) -> Option<String>,
    budget: &mut usize,
) -> Result<String, MissionError> {
    if !text.contains("${") {
        return Ok(text.to_string());
    }
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(start) = rest.find("${") {
        out.push_str(&rest[..start]);
        let after = &rest[start + 2..];
        let Some(end) = after.find('}') else {
            return Err(syntax(at, "`${` is not closed", "write ${NAME}"));
        };
        let name = &after[..end];
        let value = defines.get(name).cloned().or_else(|| env(name));
        match value {
            Some(v) => {
                *budget = budget.checked_sub(v.len()).ok_or_else(|| {
                    syntax(
                        at,
                        format!(
                            "`${{{name}}}` takes the macros' text in this file past {} MiB",
                            MAX_EXPANSION >> 20
                        ),
                        "a define probably repeats another define many times over",
                    )
                })?;
                out.push_str(&v)
            }
            None => {
                return Err(MissionError::UndefinedMacro {
                    at: at.clone(),
                    name: name.to_string(),
                });
            }
        }
        rest = &after[end + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

fn split_entry(line: &Line, text: &str, context: &str) -> Result<Entry, MissionError> {
    let Some((k, v)) = text.split_once('=') else {
        return Err(syntax(
            &line.at,
            format!("`{text}` is not `key = value` {context}"),
            "write `key = value`, or comment the line out with //",
        ));
    };
    let key = k.trim();
    if key.is_empty() {
        return Err(syntax(
            &line.at,
            format!("`{text}` has no key before `=`"),
            "write `key = value`",
        ));
    }
    Ok(Entry {
        key: key.to_string(),
        value: v.trim().to_string(),
        at: line.at.clone(),
    })
}

enum State {
    Top,
    ExpectBrace(String, Location),
    InBlock(Block),
}

pub(super) fn parse(
    text: &str,
    path: &Path,
    env: impl Fn(&str) -> Option<String>,
) -> Result<Mission, MissionError> {
    let mut lines = Vec::new();
    collect_lines(text, path, 0, &mut lines)?;
    let mut defines: HashMap<String, String> = HashMap::new();
    let mut globals = Vec::new();
    let mut blocks: Vec<Block> = Vec::new();
    let mut state = State::Top;
    let mut budget = MAX_EXPANSION;

    for line in &lines {
        if let Some(def) = strip_prefix_ci(&line.text, "define:") {
            let Some((name, value)) = def.split_once('=') else {
                return Err(syntax(
                    &line.at,
                    "`define:` without `=`",
                    "write `define: NAME = value`",
                ));
            };
            let name = name.trim();
            if name.is_empty()
                || name.contains(|c: char| c.is_whitespace() || c == '$' || c == '{' || c == '}')
            {
                return Err(syntax(
                    &line.at,
                    format!("`{name}` is not a macro name"),
                    "use letters, digits and _",
                ));
            }
            let value = expand(value.trim(), &line.at, &defines, &env, &mut budget)?;
            defines.insert(name.to_string(), value);
            continue;
        }
        let text = expand(&line.text, &line.at, &defines, &env, &mut budget)?;
        state = match state {
            State::ExpectBrace(name, at) => {
                if text == "{" {
                    State::InBlock(Block {
                        name,
                        at,
                        entries: Vec::new(),
                    })
                } else {
                    return Err(syntax(
                        &line.at,
                        format!("expected `{{` to open the block of `ProcessConfig = {name}`"),
                        "put `{` on the line after ProcessConfig",
                    ));
                }
            }
            State::Top => {
                if text == "{" || text == "}" {
                    return Err(syntax(
                        &line.at,
                        format!("unexpected `{text}`"),
                        "braces belong to a ProcessConfig block",
                    ));
                }
                let e = split_entry(line, &text, "at file level")?;
                if e.is("ProcessConfig") {
                    let (name, opened) = match e.value.strip_suffix('{') {
                        Some(n) => (n.trim().to_string(), true),
                        None => (e.value.clone(), false),
                    };
                    if name.is_empty() {
                        return Err(syntax(
                            &line.at,
                            "ProcessConfig names no app",
                            "write `ProcessConfig = pMyApp`",
                        ));
                    }
                    if blocks.iter().any(|b| b.name.eq_ignore_ascii_case(&name)) {
                        return Err(syntax(
                            &line.at,
                            format!("second block for `{name}`"),
                            "merge the two blocks, or give one app an alias",
                        ));
                    }
                    if opened {
                        State::InBlock(Block {
                            name,
                            at: line.at.clone(),
                            entries: Vec::new(),
                        })
                    } else {
                        State::ExpectBrace(name, line.at.clone())
                    }
                } else {
                    globals.push(e);
                    State::Top
                }
            }
            State::InBlock(mut block) => {
                if text == "}" {
                    blocks.push(block);
                    State::Top
                } else if text == "{" {
                    return Err(syntax(
                        &line.at,
                        "unexpected `{` inside a block",
                        "blocks do not nest",
                    ));
                } else {
                    let e = split_entry(
                        line,
                        &text,
                        &format!("inside `ProcessConfig = {}`", block.name),
                    )?;
                    if e.is("ProcessConfig") {
                        return Err(MissionError::UnterminatedBlock {
                            at: block.at,
                            name: block.name,
                        });
                    }
                    block.entries.push(e);
                    State::InBlock(block)
                }
            }
        };
    }
    match state {
        State::Top => {}
        State::ExpectBrace(name, at) | State::InBlock(Block { name, at, .. }) => {
            return Err(MissionError::UnterminatedBlock { at, name });
        }
    }
    Ok(Mission {
        path: path.to_path_buf(),
        globals,
        blocks,
    })
}
