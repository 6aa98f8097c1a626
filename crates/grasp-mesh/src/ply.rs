//! A PLY reader (ASCII, binary little- and big-endian) that never panics and never allocates
//! more than its input justifies: every count in the header is checked against the bytes that
//! follow it. Shared with `hfts`'s point-cloud reader.
//!
//! Written by hand because the crate we used (ply-rs 0.1) panics on counts that overflow `u64`
//! and trusts element counts when allocating, and no maintained replacement was at hand. The
//! reader keeps every element and property of the file, column by column.
//!
//! ```
//! let text = b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nend_header\n1.5\n-2\n";
//! let ply = grasp_mesh::ply::Ply::parse(text).unwrap();
//! assert_eq!(ply.element("vertex").unwrap().scalar("x").unwrap(), &[1.5, -2.0]);
//! ```

/// Longest header accepted, in bytes.
pub const MAX_HEADER: usize = 1 << 20;

/// A PLY scalar type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scalar {
    /// `char`/`int8`.
    I8,
    /// `uchar`/`uint8`.
    U8,
    /// `short`/`int16`.
    I16,
    /// `ushort`/`uint16`.
    U16,
    /// `int`/`int32`.
    I32,
    /// `uint`/`uint32`.
    U32,
    /// `float`/`float32`.
    F32,
    /// `double`/`float64`.
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "char" | "int8" => Self::I8,
            "uchar" | "uint8" => Self::U8,
            "short" | "int16" => Self::I16,
            "ushort" | "uint16" => Self::U16,
            "int" | "int32" => Self::I32,
            "uint" | "uint32" => Self::U32,
            "float" | "float32" => Self::F32,
            "double" | "float64" => Self::F64,
            _ => return None,
        })
    }

    /// Size in bytes in binary files.
    pub fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::F64 => 8,
        }
    }

    fn is_integer(self) -> bool {
        !matches!(self, Self::F32 | Self::F64)
    }

    /// Decodes one binary value (`b` holds at least [`Scalar::size`] bytes).
    fn decode(self, b: &[u8], big: bool) -> f64 {
        macro_rules! num {
            ($t:ty, $n:expr) => {{
                let mut a = [0u8; $n];
                a.copy_from_slice(&b[..$n]);
                (if big {
                    <$t>::from_be_bytes(a)
                } else {
                    <$t>::from_le_bytes(a)
                }) as f64
            }};
        }
        match self {
            Self::I8 => b[0] as i8 as f64,
            Self::U8 => b[0] as f64,
            Self::I16 => num!(i16, 2),
            Self::U16 => num!(u16, 2),
            Self::I32 => num!(i32, 4),
            Self::U32 => num!(u32, 4),
            Self::F32 => num!(f32, 4),
            Self::F64 => num!(f64, 8),
        }
    }
}

/// A property's values, one per row of its element.
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    /// A scalar property.
    Scalar(Vec<f64>),
    /// A list property: row `i` is `values[offsets[i]..offsets[i + 1]]`.
    List {
        /// Row starts into `values`, plus the end.
        offsets: Vec<usize>,
        /// All rows' items.
        values: Vec<f64>,
    },
}

/// A property declaration.
#[derive(Debug, Clone, PartialEq)]
pub struct Property {
    /// Its name.
    pub name: String,
    /// `None` for a scalar; the count type for a list.
    pub count: Option<Scalar>,
    /// The value (or item) type.
    pub value: Scalar,
}

/// An element with its rows, column by column.
#[derive(Debug, Clone, PartialEq)]
pub struct Element {
    /// Its name (`vertex`, `face`, …).
    pub name: String,
    /// Number of rows.
    pub rows: usize,
    /// Declared properties, in order.
    pub properties: Vec<Property>,
    /// One column per property.
    pub columns: Vec<Column>,
}

impl Element {
    /// The values of scalar property `name`.
    pub fn scalar(&self, name: &str) -> Option<&[f64]> {
        let i = self.properties.iter().position(|p| p.name == name)?;
        match &self.columns[i] {
            Column::Scalar(v) => Some(v),
            Column::List { .. } => None,
        }
    }

    /// The rows of list property `name`.
    pub fn list(&self, name: &str) -> Option<impl Iterator<Item = &[f64]>> {
        let i = self.properties.iter().position(|p| p.name == name)?;
        match &self.columns[i] {
            Column::List { offsets, values } => {
                Some(offsets.windows(2).map(move |w| &values[w[0]..w[1]]))
            }
            Column::Scalar(_) => None,
        }
    }
}

/// A parsed PLY file.
#[derive(Debug, Clone, PartialEq)]
pub struct Ply {
    /// Its elements, in file order.
    pub elements: Vec<Element>,
}

#[derive(Clone, Copy, PartialEq)]
enum Encoding {
    Ascii,
    Binary { big: bool },
}

impl Ply {
    /// Parses a whole file. Errors are messages naming the line, element or row at fault.
    pub fn parse(bytes: &[u8]) -> Result<Self, String> {
        let (encoding, mut elements, body) = header(bytes)?;
        match encoding {
            Encoding::Ascii => ascii_body(body, &mut elements)?,
            Encoding::Binary { big } => binary_body(body, big, &mut elements)?,
        }
        Ok(Self { elements })
    }

    /// Element `name`, if the file has it.
    pub fn element(&self, name: &str) -> Option<&Element> {
        self.elements.iter().find(|e| e.name == name)
    }
}

fn header(bytes: &[u8]) -> Result<(Encoding, Vec<Element>, &[u8]), String> {
    let mut pos = 0;
    let mut line_no = 0;
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        if pos >= bytes.len().min(MAX_HEADER) {
            return Err(if pos >= MAX_HEADER {
                format!("header longer than {MAX_HEADER} bytes")
            } else {
                "the header has no end_header line".into()
            });
        }
        let end = bytes[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |e| pos + e);
        let line = std::str::from_utf8(&bytes[pos..end])
            .map_err(|_| format!("header line {} is not text", line_no + 1))?
            .trim_end_matches('\r')
            .trim();
        pos = (end + 1).min(bytes.len());
        line_no += 1;
        let at = |msg: String| format!("header line {line_no}: {msg}");
        if line_no == 1 {
            if line != "ply" {
                return Err("not a PLY file (the first line is not `ply`)".into());
            }
            continue;
        }
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            [] => {}
            ["comment", ..] | ["obj_info", ..] => {}
            ["format", f, v] => {
                if *v != "1.0" {
                    return Err(at(format!("unsupported version {v}")));
                }
                encoding = Some(match *f {
                    "ascii" => Encoding::Ascii,
                    "binary_little_endian" => Encoding::Binary { big: false },
                    "binary_big_endian" => Encoding::Binary { big: true },
                    other => return Err(at(format!("unknown format `{other}`"))),
                });
            }
            ["element", name, count] => {
                let rows: usize = count
                    .parse()
                    .map_err(|_| at(format!("element `{name}`: `{count}` is not a row count")))?;
                elements.push(Element {
                    name: name.to_string(),
                    rows,
                    properties: Vec::new(),
                    columns: Vec::new(),
                });
            }
            ["property", "list", c, v, name] => {
                let count = Scalar::parse(c)
                    .filter(|s| s.is_integer())
                    .ok_or_else(|| at(format!("`{c}` is not an integer type for a list count")))?;
                let value = Scalar::parse(v).ok_or_else(|| at(format!("unknown type `{v}`")))?;
                let e = elements
                    .last_mut()
                    .ok_or_else(|| at("a property before any element".into()))?;
                e.properties.push(Property {
                    name: name.to_string(),
                    count: Some(count),
                    value,
                });
            }
            ["property", t, name] => {
                let value = Scalar::parse(t).ok_or_else(|| at(format!("unknown type `{t}`")))?;
                let e = elements
                    .last_mut()
                    .ok_or_else(|| at("a property before any element".into()))?;
                e.properties.push(Property {
                    name: name.to_string(),
                    count: None,
                    value,
                });
            }
            ["end_header"] => break,
            _ => return Err(at(format!("cannot read `{line}`"))),
        }
    }
    let encoding = encoding.ok_or("the header has no format line")?;
    Ok((encoding, elements, &bytes[pos..]))
}

/// Pre-sizes the columns of `e`, after checking that `rows` rows can fit in `available` (the
/// fewest bytes or tokens one row takes is `min_row`).
fn prepare(e: &mut Element, available: usize, min_row: usize) -> Result<(), String> {
    if e.properties.is_empty() && e.rows > 0 {
        return Err(format!("element `{}` has rows but no properties", e.name));
    }
    if min_row > 0 && e.rows > available / min_row {
        return Err(format!(
            "element `{}` claims {} rows but the data holds at most {}",
            e.name,
            e.rows,
            available / min_row
        ));
    }
    e.columns = e
        .properties
        .iter()
        .map(|p| match p.count {
            None => Column::Scalar(Vec::with_capacity(e.rows)),
            Some(_) => Column::List {
                offsets: {
                    let mut o = Vec::with_capacity(e.rows + 1);
                    o.push(0);
                    o
                },
                values: Vec::new(),
            },
        })
        .collect();
    Ok(())
}

/// A list count: a non-negative integer no larger than `left` items could hold.
fn list_len(v: f64, e: &str, row: usize, p: &str, left: usize) -> Result<usize, String> {
    if !(v >= 0.0 && v.fract() == 0.0) {
        return Err(format!("element `{e}` row {row}: list `{p}` has count {v}"));
    }
    if v > left as f64 {
        return Err(format!(
            "element `{e}` row {row}: list `{p}` counts {v} items, past the end of the data"
        ));
    }
    Ok(v as usize)
}

/// ASCII tokens with a bound on how many are left (at most one per two bytes: a digit and a
/// separator), for checking counts before allocating.
struct Tokens<'a> {
    it: std::str::SplitAsciiWhitespace<'a>,
    left: usize,
}

impl Tokens<'_> {
    fn next(&mut self, e: &str, row: usize, p: &str) -> Result<f64, String> {
        let t = self
            .it
            .next()
            .ok_or_else(|| format!("element `{e}` row {row}: the data ends before `{p}`"))?;
        self.left = self.left.saturating_sub(1);
        t.parse::<f64>()
            .map_err(|_| format!("element `{e}` row {row}: `{t}` is not a number for `{p}`"))
    }
}

fn ascii_body(body: &[u8], elements: &mut [Element]) -> Result<(), String> {
    let text = std::str::from_utf8(body).map_err(|e| {
        format!(
            "ASCII data is not text (byte {} after the header)",
            e.valid_up_to()
        )
    })?;
    let mut tokens = Tokens {
        it: text.split_ascii_whitespace(),
        left: text.len().div_ceil(2),
    };
    for e in elements.iter_mut() {
        prepare(e, tokens.left, e.properties.len())?;
        for row in 0..e.rows {
            for (p, col) in e.properties.iter().zip(e.columns.iter_mut()) {
                match col {
                    Column::Scalar(v) => v.push(tokens.next(&e.name, row, &p.name)?),
                    Column::List { offsets, values } => {
                        let c = tokens.next(&e.name, row, &p.name)?;
                        let n = list_len(c, &e.name, row, &p.name, tokens.left)?;
                        for _ in 0..n {
                            values.push(tokens.next(&e.name, row, &p.name)?);
                        }
                        offsets.push(values.len());
                    }
                }
            }
        }
    }
    Ok(())
}

/// Binary data read front to back.
struct Bytes<'a> {
    body: &'a [u8],
    pos: usize,
    big: bool,
}

impl Bytes<'_> {
    fn left(&self) -> usize {
        self.body.len() - self.pos
    }

    fn take(&mut self, t: Scalar, e: &str, row: usize, p: &str) -> Result<f64, String> {
        let b = self
            .body
            .get(self.pos..self.pos + t.size())
            .ok_or_else(|| format!("element `{e}` row {row}: the data ends before `{p}`"))?;
        self.pos += t.size();
        Ok(t.decode(b, self.big))
    }
}

fn binary_body(body: &[u8], big: bool, elements: &mut [Element]) -> Result<(), String> {
    let mut data = Bytes { body, pos: 0, big };
    for e in elements.iter_mut() {
        let min_row: usize = e
            .properties
            .iter()
            .map(|p| p.count.unwrap_or(p.value).size())
            .sum();
        prepare(e, data.left(), min_row)?;
        for row in 0..e.rows {
            for (p, col) in e.properties.iter().zip(e.columns.iter_mut()) {
                match col {
                    Column::Scalar(v) => v.push(data.take(p.value, &e.name, row, &p.name)?),
                    Column::List { offsets, values } => {
                        let count = p.count.unwrap_or(Scalar::U8);
                        let c = data.take(count, &e.name, row, &p.name)?;
                        let left = data.left() / p.value.size();
                        let n = list_len(c, &e.name, row, &p.name, left)?;
                        for _ in 0..n {
                            values.push(data.take(p.value, &e.name, row, &p.name)?);
                        }
                        offsets.push(values.len());
                    }
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ascii_and_binary_agree() {
        let ascii = b"ply\nformat ascii 1.0\ncomment x\nelement vertex 2\nproperty float x\nproperty uchar c\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n1 2\n3 4\n3 0 1 1\n";
        let a = Ply::parse(ascii).unwrap();
        let mut bin = b"ply\r\nformat binary_big_endian 1.0\r\nelement vertex 2\r\nproperty float x\r\nproperty uchar c\r\nelement face 1\r\nproperty list uchar int vertex_indices\r\nend_header\r\n".to_vec();
        for (x, c) in [(1.0f32, 2u8), (3.0, 4)] {
            bin.extend_from_slice(&x.to_be_bytes());
            bin.push(c);
        }
        bin.push(3);
        for i in [0i32, 1, 1] {
            bin.extend_from_slice(&i.to_be_bytes());
        }
        let b = Ply::parse(&bin).unwrap();
        assert_eq!(a, b);
        let f: Vec<&[f64]> = a
            .element("face")
            .unwrap()
            .list("vertex_indices")
            .unwrap()
            .collect();
        assert_eq!(f, vec![&[0.0, 1.0, 1.0][..]]);
    }

    #[test]
    fn hostile_headers_are_errors() {
        for bad in [
            &b"ply\nformat ascii 1.0\nelement vertex 99999999999999999999999\nproperty float x\nend_header\n"[..],
            b"ply\nformat ascii 1.0\nelement vertex 100000000000\nproperty float x\nend_header\n1\n",
            b"ply\nformat binary_little_endian 1.0\nelement vertex 1000\nproperty float x\nend_header\n\0\0\0\0",
            b"ply\nformat binary_little_endian 1.0\nelement face 1\nproperty list uint int v\nend_header\n\xff\xff\xff\xff",
            b"ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int v\nend_header\n-3 1 2 3\n",
            b"ply\nformat ascii 1.0\nproperty float x\nend_header\n",
            b"ply\nformat ascii 2.0\nend_header\n",
            b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n",
            b"ply\nelement vertex 1\nproperty float x\nend_header\n1\n",
            b"plx\n",
            b"",
        ] {
            assert!(Ply::parse(bad).is_err(), "{}", String::from_utf8_lossy(bad));
        }
    }
}
