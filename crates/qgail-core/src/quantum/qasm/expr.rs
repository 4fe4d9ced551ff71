//! Angle expressions of OpenQASM 2.0 statements: numbers, `pi`, `+ − * /`, unary signs
//! and parentheses, evaluated to a finite f64 or an error.

/// Index of the `)` closing an already opened `(` in `s`.
pub(super) fn matching_paren(s: &str) -> Option<usize> {
    let mut depth = 1usize;
    for (i, c) in s.char_indices() {
        match c {
            '(' => depth += 1,
            ')' => {
                depth -= 1;
                if depth == 0 {
                    return Some(i);
                }
            }
            _ => {}
        }
    }
    None
}

/// Values of a comma-separated list of angle expressions (commas inside parentheses do
/// not split).
pub(super) fn expr_list(text: &str) -> Result<Vec<f64>, String> {
    let (mut out, mut depth, mut start) = (Vec::new(), 0usize, 0);
    for (i, c) in text.char_indices() {
        match c {
            '(' => depth += 1,
            ')' => depth = depth.saturating_sub(1),
            ',' if depth == 0 => {
                out.push(expr_value(&text[start..i])?);
                start = i + 1;
            }
            _ => {}
        }
    }
    out.push(expr_value(&text[start..])?);
    Ok(out)
}

/// Value of an angle expression; a finite number or an error.
pub(super) fn expr_value(text: &str) -> Result<f64, String> {
    let mut e = Expr {
        s: text.as_bytes(),
        at: 0,
    };
    let v = e.sum(0)?;
    e.skip_ws();
    if e.at != e.s.len() {
        return Err(format!("angle `{}`: unexpected text", text.trim()));
    }
    if !v.is_finite() {
        return Err(format!("angle `{}` is not finite", text.trim()));
    }
    Ok(v)
}

/// Recursive-descent evaluator; nesting is capped so no input can exhaust the stack.
struct Expr<'a> {
    s: &'a [u8],
    at: usize,
}

const MAX_DEPTH: usize = 64;

impl Expr<'_> {
    fn skip_ws(&mut self) {
        while self.s.get(self.at).is_some_and(|c| c.is_ascii_whitespace()) {
            self.at += 1;
        }
    }
    fn peek(&mut self) -> Option<u8> {
        self.skip_ws();
        self.s.get(self.at).copied()
    }
    fn sum(&mut self, depth: usize) -> Result<f64, String> {
        let mut v = self.product(depth)?;
        while let Some(op @ (b'+' | b'-')) = self.peek() {
            self.at += 1;
            let r = self.product(depth)?;
            v = if op == b'+' { v + r } else { v - r };
        }
        Ok(v)
    }
    fn product(&mut self, depth: usize) -> Result<f64, String> {
        let mut v = self.unary(depth)?;
        while let Some(op @ (b'*' | b'/')) = self.peek() {
            self.at += 1;
            let r = self.unary(depth)?;
            v = if op == b'*' { v * r } else { v / r };
        }
        Ok(v)
    }
    fn unary(&mut self, depth: usize) -> Result<f64, String> {
        if depth > MAX_DEPTH {
            return Err(format!("angle nested deeper than {MAX_DEPTH} levels"));
        }
        match self.peek() {
            Some(b'-') => {
                self.at += 1;
                Ok(-self.unary(depth + 1)?)
            }
            Some(b'+') => {
                self.at += 1;
                self.unary(depth + 1)
            }
            Some(b'(') => {
                self.at += 1;
                let v = self.sum(depth + 1)?;
                if self.peek() != Some(b')') {
                    return Err("angle: missing `)`".into());
                }
                self.at += 1;
                Ok(v)
            }
            _ => self.number(),
        }
    }
    fn number(&mut self) -> Result<f64, String> {
        let start = self.at;
        if self.s[start..].starts_with(b"pi") {
            self.at += 2;
            return Ok(std::f64::consts::PI);
        }
        while let Some(&c) = self.s.get(self.at) {
            let exp_sign = (c == b'+' || c == b'-')
                && self.at > start
                && matches!(self.s[self.at - 1], b'e' | b'E');
            if c.is_ascii_digit() || c == b'.' || c == b'e' || c == b'E' || exp_sign {
                self.at += 1;
            } else {
                break;
            }
        }
        let t = std::str::from_utf8(&self.s[start..self.at]).unwrap_or("");
        t.parse().map_err(|_| {
            format!(
                "angle: expected a number or `pi` at `{}`",
                String::from_utf8_lossy(&self.s[start..])
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn evaluates_with_precedence_and_signs() {
        let pi = std::f64::consts::PI;
        assert_eq!(
            expr_value("2*(pi/4) - -1e-1").unwrap(),
            2.0 * (pi / 4.0) + 0.1
        );
        assert_eq!(expr_value(" -pi/2 ").unwrap(), -pi / 2.0);
        assert_eq!(expr_value("1 + 2 * 3").unwrap(), 7.0);
        assert_eq!(expr_value("6.5E+1").unwrap(), 65.0);
        for bad in ["", "1 2", "pie", "(1", "1e", "*", "0/0"] {
            assert!(expr_value(bad).is_err(), "{bad}");
        }
        assert_eq!(matching_paren("a(b)c)d"), Some(5));
    }
}
