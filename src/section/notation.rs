//! Parser for the laminate stacking notation of the paper (PHYSICS.md §11.3), e.g.
//! `[0_3/(15/-15)_3/(45/-45)_2]_s` or `[0_3/(theta1/-theta1)_3/(45/-45)_2]_s`.
//!
//! Grammar (whitespace is ignored):
//!
//! ```text
//! laminate := sequence
//! sequence := item ('/' item)*
//! item     := (angle | '(' sequence ')' | '[' sequence ']') suffix*
//! suffix   := '_' digits      repeat the item n times
//!           | '_s'            mirror: the item followed by its reverse (symmetric laminate)
//!           | '_' digits 's'  repeat n times, then mirror (e.g. `_2s`)
//! angle    := ['+' | '-' | '±'] (number | name)      `±a` stands for the pair (a/−a)
//! name     := letter (letter | digit)*               a design variable such as `theta1`
//! ```
//!
//! Plies come out in the order written (outer face first). Errors carry the character position
//! (0-based, counted in Unicode scalar values) of the offending character.

use std::fmt;

/// A ply angle as written: a fixed value in degrees, or a signed design-variable reference.
#[derive(Debug, Clone, PartialEq)]
pub enum PlyAngle {
    /// Fixed angle, degrees.
    Fixed(f64),
    /// `sign · variable`, with sign ±1 (`"-theta1"` is `Variable { name: "theta1", sign: -1 }`).
    Variable { name: String, sign: f64 },
}

impl PlyAngle {
    /// The negated angle (used by `±` and by the paper's angle convention).
    pub fn negated(&self) -> PlyAngle {
        match self {
            PlyAngle::Fixed(v) => PlyAngle::Fixed(-v),
            PlyAngle::Variable { name, sign } => PlyAngle::Variable {
                name: name.clone(),
                sign: -sign,
            },
        }
    }
}

impl fmt::Display for PlyAngle {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlyAngle::Fixed(v) => write!(f, "{v}"),
            PlyAngle::Variable { name, sign } if *sign < 0.0 => write!(f, "-{name}"),
            PlyAngle::Variable { name, .. } => write!(f, "{name}"),
        }
    }
}

/// A malformed stacking sequence: where (character index) and what.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("at position {position}: {message}")]
pub struct NotationError {
    pub position: usize,
    pub message: String,
}

/// Largest repeat count accepted, so that a typo cannot allocate gigabytes.
pub const MAX_REPEAT: usize = 1000;
/// Largest number of plies a laminate may expand to.
pub const MAX_PLIES: usize = 10_000;
/// Deepest nesting of groups accepted. The paper's sequences nest two deep; the parser is
/// recursive, so without a bound a string of thousands of `(` would exhaust the thread's stack.
pub const MAX_NESTING: usize = 16;
/// Longest stacking-sequence text accepted, in characters.
pub const MAX_TEXT_CHARS: usize = 4096;

/// Parse a whole stacking sequence into its plies (outer face first).
pub fn parse_laminate(text: &str) -> Result<Vec<PlyAngle>, NotationError> {
    check_text_len(text)?;
    let mut p = Parser::new(text);
    p.skip_ws();
    if p.peek().is_none() {
        return Err(p.error("empty stacking sequence"));
    }
    let plies = p.sequence()?;
    p.skip_ws();
    if let Some(c) = p.peek() {
        return Err(p.error(format!("unexpected '{c}'")));
    }
    Ok(plies)
}

/// Parse a single ply angle such as `"45"`, `"-theta1"` (an entry of a JSON ply array).
pub fn parse_angle(text: &str) -> Result<PlyAngle, NotationError> {
    check_text_len(text)?;
    let mut p = Parser::new(text);
    p.skip_ws();
    let plies = p.angle()?;
    p.skip_ws();
    if let Some(c) = p.peek() {
        return Err(p.error(format!("unexpected '{c}' after the angle")));
    }
    match plies.len() {
        1 => Ok(plies.into_iter().next().expect("length checked")),
        _ => Err(NotationError {
            position: 0,
            message: "a single ply is expected here, not a ± pair".into(),
        }),
    }
}

fn check_text_len(text: &str) -> Result<(), NotationError> {
    // Checked before the characters are collected, so an over-long text costs nothing.
    match text.char_indices().nth(MAX_TEXT_CHARS) {
        Some(_) => Err(NotationError {
            position: MAX_TEXT_CHARS,
            message: format!("longer than {MAX_TEXT_CHARS} characters"),
        }),
        None => Ok(()),
    }
}

struct Parser {
    chars: Vec<char>,
    pos: usize,
    /// Groups open at the current position.
    depth: usize,
}

impl Parser {
    fn new(text: &str) -> Self {
        Parser {
            chars: text.chars().collect(),
            pos: 0,
            depth: 0,
        }
    }
    fn peek(&self) -> Option<char> {
        self.chars.get(self.pos).copied()
    }
    fn skip_ws(&mut self) {
        while self.peek().is_some_and(char::is_whitespace) {
            self.pos += 1;
        }
    }
    fn error(&self, message: impl Into<String>) -> NotationError {
        NotationError {
            position: self.pos,
            message: message.into(),
        }
    }

    fn sequence(&mut self) -> Result<Vec<PlyAngle>, NotationError> {
        let mut out = self.item()?;
        loop {
            self.skip_ws();
            if self.peek() == Some('/') {
                self.pos += 1;
                let more = self.item()?;
                out.extend(more);
                self.check_len(out.len())?;
            } else {
                return Ok(out);
            }
        }
    }

    fn item(&mut self) -> Result<Vec<PlyAngle>, NotationError> {
        self.skip_ws();
        let mut plies = match self.peek() {
            Some(open @ ('(' | '[')) => {
                let close = if open == '(' { ')' } else { ']' };
                let start = self.pos;
                self.pos += 1;
                self.skip_ws();
                if self.peek() == Some(close) {
                    return Err(self.error("empty group"));
                }
                if self.depth == MAX_NESTING {
                    return Err(NotationError {
                        position: start,
                        message: format!("groups nested deeper than {MAX_NESTING}"),
                    });
                }
                self.depth += 1;
                let inner = self.sequence()?;
                self.depth -= 1;
                self.skip_ws();
                match self.peek() {
                    Some(c) if c == close => self.pos += 1,
                    Some(c) => {
                        return Err(self.error(format!(
                            "expected '/' or '{close}' (closing the '{open}' at position {start}), found '{c}'"
                        )))
                    }
                    None => {
                        return Err(self.error(format!(
                            "missing '{close}' for the '{open}' at position {start}"
                        )))
                    }
                }
                inner
            }
            Some(_) => self.angle()?,
            None => return Err(self.error("expected a ply angle or a group, found the end")),
        };
        // Suffixes.
        loop {
            self.skip_ws();
            if self.peek() != Some('_') {
                return Ok(plies);
            }
            self.pos += 1;
            self.skip_ws();
            let mut any = false;
            if self.peek().is_some_and(|c| c.is_ascii_digit()) {
                let at = self.pos;
                let n = self.integer()?;
                if n == 0 || n > MAX_REPEAT {
                    return Err(NotationError {
                        position: at,
                        message: format!("repeat count must be 1..={MAX_REPEAT}, got {n}"),
                    });
                }
                self.check_len(plies.len().saturating_mul(n))?;
                plies = (0..n).flat_map(|_| plies.iter().cloned()).collect();
                any = true;
            }
            if matches!(self.peek(), Some('s' | 'S')) {
                self.pos += 1;
                self.check_len(plies.len() * 2)?;
                let mirror: Vec<PlyAngle> = plies.iter().rev().cloned().collect();
                plies.extend(mirror);
                any = true;
            }
            if !any {
                return Err(self.error("expected a repeat count or 's' after '_'"));
            }
        }
    }

    fn check_len(&self, n: usize) -> Result<(), NotationError> {
        if n > MAX_PLIES {
            Err(self.error(format!("laminate expands to more than {MAX_PLIES} plies")))
        } else {
            Ok(())
        }
    }

    fn integer(&mut self) -> Result<usize, NotationError> {
        let start = self.pos;
        while self.peek().is_some_and(|c| c.is_ascii_digit()) {
            self.pos += 1;
        }
        let s: String = self.chars[start..self.pos].iter().collect();
        s.parse::<usize>().map_err(|_| NotationError {
            position: start,
            message: format!("repeat count '{s}' is too large"),
        })
    }

    /// One angle; `±a` yields the pair (a, −a).
    fn angle(&mut self) -> Result<Vec<PlyAngle>, NotationError> {
        self.skip_ws();
        let mut sign = 1.0;
        let mut pair = false;
        match self.peek() {
            Some('+') => self.pos += 1,
            Some('-') | Some('−') => {
                sign = -1.0;
                self.pos += 1
            }
            Some('±') => {
                pair = true;
                self.pos += 1
            }
            _ => {}
        }
        self.skip_ws();
        let start = self.pos;
        let ply = match self.peek() {
            Some(c) if c.is_ascii_digit() || c == '.' => {
                while self
                    .peek()
                    .is_some_and(|c| c.is_ascii_digit() || c == '.' || c == 'e' || c == 'E')
                {
                    self.pos += 1;
                }
                let s: String = self.chars[start..self.pos].iter().collect();
                let v: f64 = s.parse().map_err(|_| NotationError {
                    position: start,
                    message: format!("'{s}' is not a number"),
                })?;
                if !v.is_finite() {
                    return Err(NotationError {
                        position: start,
                        message: format!("angle '{s}' is not finite"),
                    });
                }
                PlyAngle::Fixed(sign * v)
            }
            Some(c) if c.is_alphabetic() => {
                while self.peek().is_some_and(char::is_alphanumeric) {
                    self.pos += 1;
                }
                let name: String = self.chars[start..self.pos].iter().collect();
                PlyAngle::Variable { name, sign }
            }
            Some(c) => return Err(self.error(format!("expected a ply angle, found '{c}'"))),
            None => return Err(self.error("expected a ply angle, found the end")),
        };
        if pair {
            let neg = ply.negated();
            Ok(vec![ply, neg])
        } else {
            Ok(vec![ply])
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixed(v: &[f64]) -> Vec<PlyAngle> {
        v.iter().map(|&x| PlyAngle::Fixed(x)).collect()
    }

    #[test]
    fn baseline_wall_expands_to_26_plies() {
        let p = parse_laminate("[0_3/(15/-15)_3/(45/-45)_2]_s").unwrap();
        let half = [
            0.0, 0.0, 0.0, 15.0, -15.0, 15.0, -15.0, 15.0, -15.0, 45.0, -45.0, 45.0, -45.0,
        ];
        let mut all = half.to_vec();
        all.extend(half.iter().rev());
        assert_eq!(p, fixed(&all));
    }

    #[test]
    fn variables_signs_nesting_and_pm() {
        let p = parse_laminate("[0/((theta1/-theta1)_2/±45)_2]").unwrap();
        assert_eq!(p.len(), 1 + 2 * (4 + 2));
        assert_eq!(
            p[2],
            PlyAngle::Variable {
                name: "theta1".into(),
                sign: -1.0
            }
        );
        assert_eq!(p[5], PlyAngle::Fixed(45.0));
        assert_eq!(p[6], PlyAngle::Fixed(-45.0));
        assert_eq!(parse_laminate("15_6").unwrap(), fixed(&[15.0; 6]));
        assert_eq!(parse_laminate("[15/30]_2s").unwrap().len(), 8);
    }

    #[test]
    fn errors_carry_positions() {
        let e = parse_laminate("[0_3/(15/-15_3]_s").unwrap_err();
        assert_eq!(e.position, 14, "{e}");
        let e = parse_laminate("[0_3/15/]").unwrap_err();
        assert_eq!(e.position, 8, "{e}");
        let e = parse_laminate("[0_x]").unwrap_err();
        assert_eq!(e.position, 3, "{e}");
        let e = parse_laminate("[0_0]").unwrap_err();
        assert_eq!(e.position, 3, "{e}");
        let e = parse_laminate("").unwrap_err();
        assert_eq!(e.position, 0);
        let e = parse_laminate("[0]]").unwrap_err();
        assert_eq!(e.position, 3);
        assert!(parse_laminate("[1_1000]_1000").is_err());
        // Nesting and length are bounded (a recursive parser must not overflow the stack).
        let deep = format!("{}0{}", "(".repeat(4000), ")".repeat(4000));
        let e = parse_laminate(&deep).unwrap_err();
        assert_eq!(e.position, MAX_TEXT_CHARS, "{e}");
        let deep = format!("{}0{}", "(".repeat(1000), ")".repeat(1000));
        let e = parse_laminate(&deep).unwrap_err();
        assert_eq!(e.position, MAX_NESTING, "{e}");
        assert!(e.message.contains("nested"), "{e}");
        let ok = format!("{}0{}", "(".repeat(MAX_NESTING), ")".repeat(MAX_NESTING));
        assert_eq!(parse_laminate(&ok).unwrap(), fixed(&[0.0]));
        assert!(parse_angle(&"1".repeat(MAX_TEXT_CHARS + 1)).is_err());
        assert!(parse_angle("±45").is_err());
        assert_eq!(
            parse_angle(" -theta2 ").unwrap(),
            PlyAngle::Variable {
                name: "theta2".into(),
                sign: -1.0
            }
        );
    }
}
