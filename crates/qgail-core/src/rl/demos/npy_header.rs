//! The header of an `.npy` array: the magic `\x93NUMPY`, a version byte pair, the header
//! length (2 bytes in version 1, 4 in versions 2 and 3), then a Python dict literal
//! `{'descr': '<f8', 'fortran_order': False, 'shape': (2, 4), }` padded with spaces and a
//! newline. Parsed by a small non-recursive reader (only strings, `True`/`False` and a
//! tuple of integers occur in it), its length bounded like NumPy's own reader does.

use std::io::Read;

/// NumPy refuses headers over 10 000 bytes unless asked; this reader allows up to 64 KiB.
const MAX_HEADER: usize = 1 << 16;

/// Element type of an array.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    Float,
    Int,
    UInt,
    Bool,
    /// `<U{n}`: UTF-32, `n` characters.
    Unicode,
    /// `|S{n}`: bytes.
    Bytes,
}

/// A parsed header.
#[derive(Clone, Debug, PartialEq)]
pub struct Header {
    pub kind: Kind,
    /// Bytes per element.
    pub item: usize,
    pub big_endian: bool,
    pub shape: Vec<usize>,
    pub fortran: bool,
}

/// Read and check the header; returns it and the number of bytes it took.
pub fn read_header<R: Read>(r: &mut R) -> Result<(Header, usize), String> {
    let mut pre = [0u8; 8];
    r.read_exact(&mut pre)
        .map_err(|e| format!("not an .npy array (no header: {e})"))?;
    if &pre[..6] != b"\x93NUMPY" {
        return Err("not an .npy array (bad magic bytes)".into());
    }
    let len = match pre[6] {
        1 => {
            let mut b = [0u8; 2];
            r.read_exact(&mut b)
                .map_err(|e| format!("truncated header ({e})"))?;
            u16::from_le_bytes(b) as usize
        }
        2 | 3 => {
            let mut b = [0u8; 4];
            r.read_exact(&mut b)
                .map_err(|e| format!("truncated header ({e})"))?;
            u32::from_le_bytes(b) as usize
        }
        v => return Err(format!("unsupported .npy format version {v}")),
    };
    if len > MAX_HEADER {
        return Err(format!(
            "header of {len} bytes is over the {MAX_HEADER} a real array needs (corrupt file?)"
        ));
    }
    let mut text = vec![0u8; len];
    r.read_exact(&mut text)
        .map_err(|e| format!("truncated header ({e})"))?;
    let text = std::str::from_utf8(&text).map_err(|_| "header is not text".to_string())?;
    let prefix = if pre[6] == 1 { 10 } else { 12 };
    Ok((parse_header(text)?, prefix + len))
}

/// Parse the dict literal of a header.
fn parse_header(text: &str) -> Result<Header, String> {
    let mut p = Parser {
        s: text.trim_end().as_bytes(),
        i: 0,
    };
    let (mut descr, mut fortran, mut shape) = (None, None, None);
    p.expect(b'{')?;
    loop {
        p.skip_ws();
        if p.eat(b'}') {
            break;
        }
        let key = p.string()?;
        p.expect(b':')?;
        match key.as_str() {
            "descr" => descr = Some(p.descr()?),
            "fortran_order" => fortran = Some(p.boolean()?),
            "shape" => shape = Some(p.tuple()?),
            other => return Err(format!("header has an unknown key `{other}`")),
        }
        p.skip_ws();
        if !p.eat(b',') {
            p.expect(b'}')?;
            break;
        }
    }
    p.skip_ws();
    if p.i != p.s.len() {
        return Err("header has text after its dict".into());
    }
    let (kind, item, big_endian) = descr.ok_or("header lacks `descr`")?;
    Ok(Header {
        kind,
        item,
        big_endian,
        shape: shape.ok_or("header lacks `shape`")?,
        fortran: fortran.ok_or("header lacks `fortran_order`")?,
    })
}

struct Parser<'a> {
    s: &'a [u8],
    i: usize,
}

impl Parser<'_> {
    fn skip_ws(&mut self) {
        while self.i < self.s.len() && self.s[self.i].is_ascii_whitespace() {
            self.i += 1;
        }
    }
    fn eat(&mut self, c: u8) -> bool {
        self.skip_ws();
        let hit = self.s.get(self.i) == Some(&c);
        self.i += usize::from(hit);
        hit
    }
    fn expect(&mut self, c: u8) -> Result<(), String> {
        if self.eat(c) {
            Ok(())
        } else {
            Err(format!(
                "malformed header: expected `{}` at byte {}",
                c as char, self.i
            ))
        }
    }
    fn string(&mut self) -> Result<String, String> {
        self.skip_ws();
        let q = match self.s.get(self.i) {
            Some(&q @ (b'\'' | b'"')) => q,
            _ => {
                return Err(format!(
                    "malformed header: expected a string at byte {}",
                    self.i
                ))
            }
        };
        let start = self.i + 1;
        let end = self.s[start..]
            .iter()
            .position(|&c| c == q)
            .ok_or("malformed header: unterminated string")?;
        self.i = start + end + 1;
        Ok(String::from_utf8_lossy(&self.s[start..start + end]).into_owned())
    }
    fn word(&mut self) -> &[u8] {
        self.skip_ws();
        let start = self.i;
        while self.i < self.s.len() && self.s[self.i].is_ascii_alphanumeric() {
            self.i += 1;
        }
        &self.s[start..self.i]
    }
    fn boolean(&mut self) -> Result<bool, String> {
        match self.word() {
            b"True" => Ok(true),
            b"False" => Ok(false),
            _ => Err("malformed header: `fortran_order` must be True or False".into()),
        }
    }
    fn tuple(&mut self) -> Result<Vec<usize>, String> {
        self.expect(b'(')?;
        let mut dims = Vec::new();
        while !self.eat(b')') {
            let w = self.word();
            let text = std::str::from_utf8(w).unwrap_or("");
            let d: usize = text
                .trim_end_matches('L')
                .parse()
                .map_err(|_| format!("malformed header: shape entry `{text}` is not a size"))?;
            if dims.len() >= 32 {
                return Err("shape has more than 32 dimensions".into());
            }
            dims.push(d);
            if !self.eat(b',') {
                self.expect(b')')?;
                break;
            }
        }
        Ok(dims)
    }
    fn descr(&mut self) -> Result<(Kind, usize, bool), String> {
        self.skip_ws();
        if self.s.get(self.i) == Some(&b'[') {
            return Err("structured arrays (a list as `descr`) are not supported".into());
        }
        let d = self.string()?;
        let bad = || format!("unsupported dtype `{d}`");
        let mut chars = d.chars();
        let order = chars.next().ok_or_else(bad)?;
        let big_endian = match order {
            '<' | '|' | '=' => false,
            '>' => true,
            _ => return Err(bad()),
        };
        let code = chars.next().ok_or_else(bad)?;
        if code == 'O' {
            return Err("object arrays (pickled Python objects) are not supported".into());
        }
        let n: usize = chars.as_str().parse().map_err(|_| bad())?;
        let (kind, item) = match (code, n) {
            ('f', 4 | 8) => (Kind::Float, n),
            ('i', 1 | 2 | 4 | 8) => (Kind::Int, n),
            ('u', 1 | 2 | 4 | 8) => (Kind::UInt, n),
            ('b', 1) => (Kind::Bool, 1),
            ('U', 1..=4096) => (Kind::Unicode, 4 * n),
            ('S', 1..=16384) => (Kind::Bytes, n),
            _ => return Err(bad()),
        };
        Ok((kind, item, big_endian))
    }
}
