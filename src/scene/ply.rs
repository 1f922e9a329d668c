//! Sphere files: PLY (ascii, binary little and big endian) read straight into the scene model.
//!
//! The header is read line by line; then the data is streamed through a buffer, value by value,
//! into the scene's `Vec<Sphere>`, with no per-vertex maps or strings. The vertex count is checked
//! against the file's size and the scene's sphere cap before anything is allocated for it, and
//! every value against the same rules as `[[spheres]]` ([`mod@super::load`]), so that a bad file is
//! refused naming the file, the vertex and the property.
//!
//! Elements before `vertex` are read past (their lists included); what follows the vertices is
//! not read. Properties that name no sphere field are skipped.

use std::fs::File;
use std::io::{BufRead, BufReader, ErrorKind, Read};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use glam::Vec3;
use rayon::prelude::*;

use super::load::{sphere_number, CHANNEL, RADIUS, REFLECTIVE, SPECULAR};
use super::{Sphere, MAX_SPHERES};
use crate::error::SceneError;

/// A header line longer than this is not a PLY header (a binary file read as text, say).
const MAX_HEADER_LINE: usize = 4096;
/// Nor is a header of more lines than this.
const MAX_HEADER_LINES: usize = 10_000;
/// Read buffer: large enough that the per-value reads stay in memory most of the time.
const BUFFER_BYTES: usize = 1 << 20;
/// The longest ascii value read: far more than any number needs (a double's shortest round
/// trip takes 24 characters, `%f` of 3e38 takes 46), and a bound on the memory one word takes.
const MAX_WORD: usize = 1024;

/// The scalar types of PLY, under either of their names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scalar {
    Char,
    UChar,
    Short,
    UShort,
    Int,
    UInt,
    Float,
    Double,
}

impl Scalar {
    fn parse(name: &str) -> Option<Scalar> {
        Some(match name {
            "char" | "int8" => Scalar::Char,
            "uchar" | "uint8" => Scalar::UChar,
            "short" | "int16" => Scalar::Short,
            "ushort" | "uint16" => Scalar::UShort,
            "int" | "int32" => Scalar::Int,
            "uint" | "uint32" => Scalar::UInt,
            "float" | "float32" => Scalar::Float,
            "double" | "float64" => Scalar::Double,
            _ => return None,
        })
    }

    fn bytes(self) -> usize {
        match self {
            Scalar::Char | Scalar::UChar => 1,
            Scalar::Short | Scalar::UShort => 2,
            Scalar::Int | Scalar::UInt | Scalar::Float => 4,
            Scalar::Double => 8,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Scalar::Char => "char",
            Scalar::UChar => "uchar",
            Scalar::Short => "short",
            Scalar::UShort => "ushort",
            Scalar::Int => "int",
            Scalar::UInt => "uint",
            Scalar::Float => "float",
            Scalar::Double => "double",
        }
    }

    /// The range of an integer type; `None` for the two real ones.
    fn integer_range(self) -> Option<(i64, i64)> {
        Some(match self {
            Scalar::Char => (i8::MIN.into(), i8::MAX.into()),
            Scalar::UChar => (0, u8::MAX.into()),
            Scalar::Short => (i16::MIN.into(), i16::MAX.into()),
            Scalar::UShort => (0, u16::MAX.into()),
            Scalar::Int => (i32::MIN.into(), i32::MAX.into()),
            Scalar::UInt => (0, u32::MAX.into()),
            Scalar::Float | Scalar::Double => return None,
        })
    }

    /// `value` as the file wrote it, for messages: integers without a fraction, a float with
    /// the digits of its own precision.
    fn show(self, value: f64) -> String {
        // Exponents for the very large and the very small, rather than hundreds of digits.
        let huge = value.is_finite() && value != 0.0 && !(1e-6..1e16).contains(&value.abs());
        match self {
            Scalar::Float | Scalar::Double if huge => format!("{value:e}"),
            Scalar::Float => (value as f32).to_string(),
            Scalar::Double => value.to_string(),
            _ => (value as i64).to_string(),
        }
    }
}

/// The fields of a sphere that vertex properties fill, in the order they are checked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Field {
    X,
    Y,
    Z,
    Radius,
    Red,
    Green,
    Blue,
    Specular,
    Reflective,
}

const FIELDS: [(Field, &str); 9] = [
    (Field::X, "x"),
    (Field::Y, "y"),
    (Field::Z, "z"),
    (Field::Radius, "radius"),
    (Field::Red, "red"),
    (Field::Green, "green"),
    (Field::Blue, "blue"),
    (Field::Specular, "specular"),
    (Field::Reflective, "reflective"),
];

/// What a field takes when the file has no property for it (SCENES.md).
const DEFAULTS: [f64; 9] = [
    0.0,
    0.0,
    0.0,
    0.0,
    255.0,
    255.0,
    255.0,
    Sphere::MATTE as f64,
    0.0,
];

#[derive(Debug, Clone, Copy)]
enum Kind {
    Scalar(Scalar),
    /// A list: the type of its length, and of its items.
    List(Scalar, Scalar),
}

#[derive(Debug)]
struct Property {
    name: String,
    kind: Kind,
    /// The sphere field it fills, for a scalar property of the vertex element.
    field: Option<Field>,
}

#[derive(Debug)]
struct Element {
    name: String,
    count: u64,
    properties: Vec<Property>,
    /// The header line that declares it.
    line: usize,
}

impl Element {
    /// The fewest bytes one element's data can take: lists may be empty, and an ascii value is
    /// at least one character and a separator.
    fn min_bytes(&self, format: Format) -> u64 {
        let per_value = |scalar: Scalar| match format {
            Format::Ascii => 2,
            Format::Binary { .. } => scalar.bytes() as u64,
        };
        self.properties
            .iter()
            .map(|property| match property.kind {
                Kind::Scalar(scalar) | Kind::List(scalar, _) => per_value(scalar),
            })
            .sum()
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Ascii,
    Binary { big_endian: bool },
}

/// A PLY file being read: its name in messages, and the error constructors.
struct Reading<'a> {
    file: &'a str,
}

impl Reading<'_> {
    fn error(&self, line: Option<usize>, message: String) -> SceneError {
        SceneError {
            file: self.file.to_owned(),
            location: line.map(|line| (line, 1)),
            key: None,
            message,
        }
    }

    fn io(&self, error: &std::io::Error) -> SceneError {
        self.error(
            None,
            format!("cannot read: {}", super::load::io_reason(error)),
        )
    }
}

/// Appends the spheres of the PLY file at `path` (`file` names it in messages) to `spheres`,
/// and returns how many it held. Refuses a file that would take the scene past
/// [`MAX_SPHERES`].
pub fn read_spheres(
    path: &Path,
    file: &str,
    spheres: &mut Vec<Sphere>,
) -> Result<usize, SceneError> {
    let reading = Reading { file };
    // Looked at before it is opened: opening a FIFO waits for a writer.
    let metadata = std::fs::metadata(path).map_err(|error| reading.io(&error))?;
    if metadata.is_dir() {
        return Err(reading.error(None, "is a directory, not a PLY file".to_owned()));
    }
    if !metadata.is_file() {
        return Err(reading.error(
            None,
            "is not a regular file (a FIFO, a device or a socket): a sphere file must be a regular file, whose size is checked against its header before it is read".to_owned(),
        ));
    }
    let handle = File::open(path).map_err(|error| reading.io(&error))?;
    let mut input = BufReader::with_capacity(BUFFER_BYTES, handle);
    let (format, elements, header_bytes) = header(&mut input, &reading)?;
    let vertex_at = elements
        .iter()
        .position(|element| element.name == "vertex")
        .ok_or_else(|| {
            reading.error(
                None,
                "has no `vertex` element (one vertex per sphere)".to_owned(),
            )
        })?;
    let vertex = &elements[vertex_at];
    for (field, name) in &FIELDS[..4] {
        if !vertex.properties.iter().any(|p| p.field == Some(*field)) {
            let message = format!(
                "the vertex element has no property `{name}`: x, y, z and radius are required"
            );
            return Err(reading.error(Some(vertex.line), message));
        }
    }
    // Refuse an impossible count before allocating for it.
    let needed = elements[..=vertex_at]
        .iter()
        .try_fold(0u64, |sum, e| {
            e.count.checked_mul(e.min_bytes(format))?.checked_add(sum)
        })
        .unwrap_or(u64::MAX);
    let available = metadata.len().saturating_sub(header_bytes);
    // The last ascii value needs no separator.
    let needed = if format == Format::Ascii {
        needed.saturating_sub(1)
    } else {
        needed
    };
    if needed > available {
        let message = format!(
            "declares {} vertices, which take at least {needed} bytes, but {available} bytes follow the header: the file is truncated or the count is wrong",
            vertex.count
        );
        return Err(reading.error(Some(vertex.line), message));
    }
    let room = MAX_SPHERES - spheres.len().min(MAX_SPHERES);
    let count = usize::try_from(vertex.count).ok().filter(|&count| count <= room).ok_or_else(|| {
        let message = format!(
            "declares {} vertices; with the {} spheres before it the scene would hold more than {MAX_SPHERES} (the sphere cap)",
            vertex.count,
            spheres.len()
        );
        reading.error(Some(vertex.line), message)
    })?;
    spheres.try_reserve_exact(count).map_err(|_| {
        reading.error(
            None,
            format!("cannot allocate memory for {count} more spheres"),
        )
    })?;
    match format {
        Format::Ascii => data(
            &mut Ascii::new(input),
            &reading,
            &elements[..=vertex_at],
            spheres,
        ),
        Format::Binary { big_endian } => {
            let fixed = vertex
                .properties
                .iter()
                .all(|property| matches!(property.kind, Kind::Scalar(_)));
            let mut values = Binary { input, big_endian };
            if fixed {
                skip_elements(&mut values, &reading, &elements[..vertex_at])?;
                binary_vertices(&mut values.input, big_endian, &reading, vertex, spheres)
            } else {
                data(&mut values, &reading, &elements[..=vertex_at], spheres)
            }
        }
    }?;
    Ok(count)
}

/// Reads the header: the format, the elements, and the header's length in bytes.
fn header(
    input: &mut impl BufRead,
    reading: &Reading,
) -> Result<(Format, Vec<Element>, u64), SceneError> {
    let mut line = Vec::new();
    let mut bytes = 0u64;
    let mut number = 0;
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        line.clear();
        let read = input
            .by_ref()
            .take(MAX_HEADER_LINE as u64 + 1)
            .read_until(b'\n', &mut line)
            .map_err(|error| reading.io(&error))?;
        number += 1;
        bytes += read as u64;
        let not_ply = || {
            reading.error(
                None,
                "is not a PLY file: it must start with the line `ply`".to_owned(),
            )
        };
        // Past the first line, what is wrong with a line that is not a whole header line.
        let problem = match std::str::from_utf8(&line) {
            Ok(_) if read > MAX_HEADER_LINE => Some("is not a PLY header line (too long)"),
            Ok(text) if !text.ends_with('\n') => {
                Some("the header ends before `end_header`: the file is truncated")
            }
            Ok(_) => None,
            Err(_) => Some("is not a PLY header line (not text)"),
        };
        if let Some(problem) = problem {
            return Err(if number == 1 {
                not_ply()
            } else {
                reading.error(Some(number), problem.to_owned())
            });
        }
        let text = std::str::from_utf8(&line).expect("checked above");
        let text = text.trim_end_matches(['\n', '\r']);
        if number == 1 {
            if text != "ply" {
                return Err(not_ply());
            }
            continue;
        }
        if number > MAX_HEADER_LINES {
            return Err(reading.error(
                Some(number),
                format!("the header is longer than {MAX_HEADER_LINES} lines"),
            ));
        }
        let bad = |message: String| reading.error(Some(number), message);
        let words: Vec<&str> = text.split_ascii_whitespace().collect();
        match words.as_slice() {
            [] | ["comment" | "obj_info", ..] => {}
            ["format", name, version] => {
                if format.is_some() {
                    return Err(bad("a second `format` line".to_owned()));
                }
                format = Some(match *name {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::Binary { big_endian: false },
                    "binary_big_endian" => Format::Binary { big_endian: true },
                    _ => return Err(bad(format!(
                        "unknown format `{name}`; PLY formats are ascii, binary_little_endian and binary_big_endian"
                    ))),
                });
                if *version != "1.0" {
                    return Err(bad(format!("unknown PLY version {version}; only 1.0 is defined")));
                }
            }
            ["element", name, count] => {
                let count = count.parse::<u64>().map_err(|_| {
                    bad(format!("element `{name}` has the count `{count}`, which is not an integer >= 0"))
                })?;
                elements.push(Element { name: (*name).to_owned(), count, properties: Vec::new(), line: number });
            }
            ["property", rest @ ..] => {
                let Some(element) = elements.last_mut() else {
                    return Err(bad("a property before any element".to_owned()));
                };
                let (kind, name) = match rest {
                    [scalar, name] => (Scalar::parse(scalar).map(Kind::Scalar), *name),
                    ["list", count, item, name] => {
                        let count = Scalar::parse(count).filter(|c| c.integer_range().is_some());
                        (count.zip(Scalar::parse(item)).map(|(c, i)| Kind::List(c, i)), *name)
                    }
                    _ => return Err(bad(format!("`{text}` is not a property line (`property TYPE NAME` or `property list COUNT_TYPE TYPE NAME`)"))),
                };
                let Some(kind) = kind else {
                    return Err(bad(format!(
                        "unknown type in `{text}`; PLY types are char, uchar, short, ushort, int, uint, float, double (or int8 ... float64), list lengths an integer type"
                    )));
                };
                if element.properties.iter().any(|p| p.name == name) {
                    return Err(bad(format!("element `{}` has two properties `{name}`", element.name)));
                }
                let field = FIELDS.iter().find(|(_, n)| *n == name).map(|(f, _)| *f);
                let field = if element.name == "vertex" { field } else { None };
                if let (Some(_), Kind::List(..)) = (field, kind) {
                    return Err(bad(format!("vertex property `{name}` must be a number, not a list")));
                }
                element.properties.push(Property { name: name.to_owned(), kind, field });
            }
            ["end_header"] => {
                let format = format.ok_or_else(|| bad("the header has no `format` line".to_owned()))?;
                return Ok((format, elements, bytes));
            }
            _ => return Err(bad(format!(
                "`{}` is not a PLY header line (format, element, property, comment, obj_info, end_header)",
                cut(text)
            ))),
        }
    }
}

/// At most 60 characters of `text`, for quoting.
fn cut(text: &str) -> String {
    match text.char_indices().nth(60) {
        Some((end, _)) => format!("{} ...", &text[..end]),
        None => text.to_owned(),
    }
}

/// A value that cannot be read, before it is placed at its vertex and property.
enum Unreadable {
    /// The file ends first.
    End,
    /// An ascii word that is not a number of the type.
    Word(String),
    /// An ascii word longer than [`MAX_WORD`] characters.
    Long,
    Io(std::io::Error),
}

/// The data section, one value at a time, in either encoding.
trait Values {
    fn value(&mut self, scalar: Scalar) -> Result<f64, Unreadable>;
}

struct Binary<R> {
    input: R,
    big_endian: bool,
}

impl<R: Read> Values for Binary<R> {
    #[inline]
    fn value(&mut self, scalar: Scalar) -> Result<f64, Unreadable> {
        let mut bytes = [0u8; 8];
        let bytes = &mut bytes[..scalar.bytes()];
        self.input
            .read_exact(bytes)
            .map_err(|error| match error.kind() {
                ErrorKind::UnexpectedEof => Unreadable::End,
                _ => Unreadable::Io(error),
            })?;
        Ok(decode(scalar, bytes, self.big_endian))
    }
}

/// The value of `scalar` in its `bytes` (exactly `scalar.bytes()` of them).
#[inline(always)]
fn decode(scalar: Scalar, bytes: &[u8], big_endian: bool) -> f64 {
    /// The bytes in little-endian order.
    #[inline]
    fn ordered<const N: usize>(bytes: &[u8], big_endian: bool) -> [u8; N] {
        let mut array: [u8; N] = bytes.try_into().expect("as many bytes as the type takes");
        if big_endian {
            array.reverse();
        }
        array
    }
    match scalar {
        Scalar::Char => f64::from(i8::from_le_bytes(ordered(bytes, big_endian))),
        Scalar::UChar => f64::from(u8::from_le_bytes(ordered(bytes, big_endian))),
        Scalar::Short => f64::from(i16::from_le_bytes(ordered(bytes, big_endian))),
        Scalar::UShort => f64::from(u16::from_le_bytes(ordered(bytes, big_endian))),
        Scalar::Int => f64::from(i32::from_le_bytes(ordered(bytes, big_endian))),
        Scalar::UInt => f64::from(u32::from_le_bytes(ordered(bytes, big_endian))),
        Scalar::Float => f64::from(f32::from_le_bytes(ordered(bytes, big_endian))),
        Scalar::Double => f64::from_le_bytes(ordered(bytes, big_endian)),
    }
}

struct Ascii<R> {
    input: R,
    /// The word read, up to [`MAX_WORD`] bytes of it.
    word: Vec<u8>,
    /// The whole word's length, which may be more.
    length: usize,
}

impl<R: BufRead> Ascii<R> {
    fn new(input: R) -> Ascii<R> {
        Ascii {
            input,
            word: Vec::with_capacity(64),
            length: 0,
        }
    }

    /// The next whitespace-separated word into `self.word`; false at the end of the file.
    fn next_word(&mut self) -> std::io::Result<bool> {
        self.word.clear();
        self.length = 0;
        loop {
            let buffer = self.input.fill_buf()?;
            if buffer.is_empty() {
                return Ok(self.length > 0);
            }
            let mut used = 0;
            let mut done = false;
            for &byte in buffer {
                used += 1;
                if byte.is_ascii_whitespace() {
                    if self.length > 0 {
                        done = true;
                        break;
                    }
                } else {
                    self.length += 1;
                    if self.word.len() < MAX_WORD {
                        self.word.push(byte);
                    }
                }
            }
            self.input.consume(used);
            if done {
                return Ok(true);
            }
        }
    }
}

impl<R: BufRead> Values for Ascii<R> {
    fn value(&mut self, scalar: Scalar) -> Result<f64, Unreadable> {
        if !self.next_word().map_err(Unreadable::Io)? {
            return Err(Unreadable::End);
        }
        if self.length > MAX_WORD {
            return Err(Unreadable::Long);
        }
        let word = std::str::from_utf8(&self.word).unwrap_or("");
        let value = match scalar.integer_range() {
            Some((low, high)) => word
                .parse::<i64>()
                .ok()
                .filter(|v| (low..=high).contains(v))
                .map(|v| v as f64),
            // Decimal text, read as TOML's numbers are: to the nearest double, then to f32.
            None => word.parse::<f64>().ok(),
        };
        value.ok_or_else(|| Unreadable::Word(cut(&String::from_utf8_lossy(&self.word))))
    }
}

/// The error of a value that cannot be read: element `index`, its `property`.
fn unreadable(
    reading: &Reading,
    element: &Element,
    index: u64,
    property: &Property,
    problem: Unreadable,
) -> SceneError {
    let what = if element.name == "vertex" {
        format!("vertex {index}")
    } else {
        format!("element `{}` {index}", element.name)
    };
    let message = match problem {
        Unreadable::End => format!(
            "{what}: the data ends before property `{}`: the file is truncated (the header declares {} `{}` elements)",
            property.name, element.count, element.name
        ),
        Unreadable::Word(word) => {
            let scalar = match property.kind {
                Kind::Scalar(scalar) | Kind::List(_, scalar) => scalar,
            };
            format!("{what}: property `{}` must be a {} number, got `{word}`", property.name, scalar.name())
        }
        Unreadable::Long => format!(
            "{what}: property `{}` is a word of more than {MAX_WORD} characters, longer than any number needs",
            property.name
        ),
        Unreadable::Io(error) => format!("cannot read: {}", super::load::io_reason(&error)),
    };
    reading.error(None, message)
}

/// Reads `elements` (the vertex element last) and appends a sphere per vertex.
fn data(
    values: &mut impl Values,
    reading: &Reading,
    elements: &[Element],
    spheres: &mut Vec<Sphere>,
) -> Result<(), SceneError> {
    let (vertex, before) = elements
        .split_last()
        .expect("the vertex element is included");
    skip_elements(values, reading, before)?;
    for index in 0..vertex.count {
        let mut fields = DEFAULTS;
        read_element(values, reading, vertex, index, &mut |property, value| {
            if let Some(field) = property.field {
                fields[field as usize] = value;
            }
        })?;
        spheres.push(sphere(&fields, vertex, index, reading)?);
    }
    Ok(())
}

/// Reads past the data of `elements`.
fn skip_elements(
    values: &mut impl Values,
    reading: &Reading,
    elements: &[Element],
) -> Result<(), SceneError> {
    for element in elements {
        // An element of no properties has no data, however many of it the header declares.
        if element.properties.is_empty() {
            continue;
        }
        for index in 0..element.count {
            read_element(values, reading, element, index, &mut |_, _| {})?;
        }
    }
    Ok(())
}

/// Element `index`'s values, each handed to `keep` with its property.
fn read_element(
    values: &mut impl Values,
    reading: &Reading,
    element: &Element,
    index: u64,
    keep: &mut dyn FnMut(&Property, f64),
) -> Result<(), SceneError> {
    for property in &element.properties {
        let fail = |problem| unreadable(reading, element, index, property, problem);
        match property.kind {
            Kind::Scalar(scalar) => keep(property, values.value(scalar).map_err(fail)?),
            Kind::List(count, item) => {
                let length = values.value(count).map_err(fail)?;
                if length < 0.0 {
                    return Err(fail(Unreadable::Word(length.to_string())));
                }
                for _ in 0..length as u64 {
                    values.value(item).map_err(fail)?;
                }
            }
        }
    }
    Ok(())
}

/// Vertices read per block by [`binary_vertices`], and the fewest a task of its parallel
/// decoding takes.
const BLOCK_VERTICES: usize = 1 << 16;
const TASK_VERTICES: usize = 1 << 10;
/// How many spheres' memory is mapped at once ahead of the blocks (40 MB).
const MAP_AHEAD_VERTICES: usize = 16 * BLOCK_VERTICES;

/// What a bad vertex is decoded to until its block is taken back out.
const UNREAD: Sphere = Sphere {
    center: Vec3::ZERO,
    radius: 0.0,
    color: Vec3::ZERO,
    specular: None,
    reflective: 0.0,
};

/// The vertices of a binary file whose vertex element has no list, so that every vertex is a
/// record of the same bytes: read a block of records at a time, decoded and checked in
/// parallel straight into `spheres`, with the error of the first bad vertex as the one-value
/// reader would give it.
fn binary_vertices(
    input: &mut (impl Read + Send),
    big_endian: bool,
    reading: &Reading,
    vertex: &Element,
    spheres: &mut Vec<Sphere>,
) -> Result<(), SceneError> {
    // Where each property's value lies in a record, and the field it fills.
    let mut layout = Vec::with_capacity(vertex.properties.len());
    let mut record = 0;
    for property in &vertex.properties {
        let Kind::Scalar(scalar) = property.kind else {
            unreachable!("only called for vertices without lists")
        };
        layout.push((record, scalar, property.field));
        record += scalar.bytes();
    }
    // The one-vertex decoding, which finds a bad vertex's error.
    let decode_vertex = |bytes: &[u8], index: u64| {
        let mut fields = DEFAULTS;
        for &(offset, scalar, field) in &layout {
            if let Some(field) = field {
                fields[field as usize] =
                    decode(scalar, &bytes[offset..offset + scalar.bytes()], big_endian);
            }
        }
        sphere(&fields, vertex, index, reading)
    };
    let block_vertices = BLOCK_VERTICES.min(vertex.count as usize);
    // The file's next block is read (on another thread) while the last one is decoded: alone,
    // the reading took a tenth of the load's time, the pool idle meanwhile.
    let mut block = vec![0u8; block_vertices * record];
    let mut next_block = vec![0u8; block_vertices * record];
    let vertices_from = |first: u64| (vertex.count - first).min(BLOCK_VERTICES as u64) as usize;
    // The block's numbers, a property at a time; a field without a property keeps its default.
    let mut numbers = vec![DEFAULTS.map(|value| value as f32); block_vertices];
    let mut first = 0u64;
    // The spheres' memory is mapped ahead of the blocks that fill it
    // (`memory::map_spare_capacity`), a window at a time: a file that turns out bad part way
    // through has not made the memory of every sphere it declares resident.
    let mut mapped_until = spheres.len();
    let mut read = fill(input, &mut block[..vertices_from(0) * record]);
    while first < vertex.count {
        let vertices = vertices_from(first);
        let next = first + vertices as u64;
        // Nothing past the last block.
        let next_bytes = vertices_from(next) * record;
        let filled = read.map_err(|error| reading.io(&error))?;
        let decode_block = || -> Result<(), SceneError> {
            let whole = filled / record;
            let records = &block[..whole * record];
            let numbers = &mut numbers[..whole];
            numbers
                .par_chunks_mut(TASK_VERTICES)
                .zip(records.par_chunks(TASK_VERTICES * record))
                .for_each(|(numbers, records)| {
                    for &(offset, scalar, field) in &layout {
                        if let Some(field) = field {
                            decode_column(
                                scalar, big_endian, records, record, offset, field, numbers,
                            );
                        }
                    }
                });
            // Written in place, in parallel (the vector has room for every vertex); a bad vertex
            // only notes its place in the block, and the first one's error is made again
            // afterwards, with the block's spheres taken back out.
            let kept = spheres.len();
            if kept + whole > mapped_until {
                crate::memory::map_spare_capacity(spheres, MAP_AHEAD_VERTICES);
                mapped_until = kept + MAP_AHEAD_VERTICES;
            }
            let first_bad = AtomicUsize::new(usize::MAX);
            spheres.par_extend(
                numbers
                    .par_iter()
                    .with_min_len(TASK_VERTICES)
                    .enumerate()
                    .map(|(at, numbers)| {
                        checked_sphere(numbers).unwrap_or_else(|| {
                            first_bad.fetch_min(at, Ordering::Relaxed);
                            UNREAD
                        })
                    }),
            );
            let bad = first_bad.into_inner();
            if bad != usize::MAX {
                spheres.truncate(kept);
                let bytes = &records[bad * record..(bad + 1) * record];
                let error = decode_vertex(bytes, first + bad as u64);
                return Err(error.expect_err("a vertex decodes the same every time"));
            }
            if whole < vertices {
                // The file ends inside this vertex: name the property it ends before.
                let left = filled - whole * record;
                let (_, property) = layout
                    .iter()
                    .zip(&vertex.properties)
                    .find(|((offset, scalar, _), _)| offset + scalar.bytes() > left)
                    .expect("a record ends with its last property");
                return Err(unreadable(
                    reading,
                    vertex,
                    first + whole as u64,
                    property,
                    Unreadable::End,
                ));
            }
            Ok(())
        };
        // This block's errors first: they come before the next block's in the file.
        let (read_next, decoded) =
            rayon::join(|| fill(input, &mut next_block[..next_bytes]), decode_block);
        decoded?;
        read = read_next;
        std::mem::swap(&mut block, &mut next_block);
        first = next;
    }
    Ok(())
}

/// Decodes one property of every record in `records` (`record` bytes each, the property's
/// value at `offset`) into `field` of the matching `numbers`, as the f32 the sphere keeps.
///
/// A column at a time, with the type matched once for the column: decoding a vertex at a time,
/// the match on each property's type and a store of each field to a place known only at run
/// time made reading 10^7 vertices cost most of a second.
fn decode_column(
    scalar: Scalar,
    big_endian: bool,
    records: &[u8],
    record: usize,
    offset: usize,
    field: Field,
    numbers: &mut [Numbers],
) {
    let mut column = |value: &dyn Fn(&[u8]) -> f64| {
        for (numbers, bytes) in numbers.iter_mut().zip(records.chunks_exact(record)) {
            numbers[field as usize] = value(&bytes[offset..]) as f32;
        }
    };
    // Each arm is its own loop, `decode` folded to the one type.
    match scalar {
        Scalar::Char => column(&|bytes| decode(Scalar::Char, &bytes[..1], big_endian)),
        Scalar::UChar => column(&|bytes| decode(Scalar::UChar, &bytes[..1], big_endian)),
        Scalar::Short => column(&|bytes| decode(Scalar::Short, &bytes[..2], big_endian)),
        Scalar::UShort => column(&|bytes| decode(Scalar::UShort, &bytes[..2], big_endian)),
        Scalar::Int => column(&|bytes| decode(Scalar::Int, &bytes[..4], big_endian)),
        Scalar::UInt => column(&|bytes| decode(Scalar::UInt, &bytes[..4], big_endian)),
        Scalar::Float => column(&|bytes| decode(Scalar::Float, &bytes[..4], big_endian)),
        Scalar::Double => column(&|bytes| decode(Scalar::Double, &bytes[..8], big_endian)),
    }
}

/// Reads into `buffer` until it is full or the input ends; how many bytes were read.
fn fill(input: &mut impl Read, buffer: &mut [u8]) -> std::io::Result<usize> {
    let mut filled = 0;
    while filled < buffer.len() {
        match input.read(&mut buffer[filled..]) {
            Ok(0) => break,
            Ok(read) => filled += read,
            Err(error) if error.kind() == ErrorKind::Interrupted => {}
            Err(error) => return Err(error),
        }
    }
    Ok(filled)
}

/// One vertex's fields as the f32 a sphere keeps, before they are checked, in [`FIELDS`] order.
type Numbers = [f32; 9];

/// The sphere of one vertex's fields, each checked as `[[spheres]]` checks it.
#[inline]
fn sphere(
    fields: &[f64; 9],
    vertex: &Element,
    index: u64,
    reading: &Reading,
) -> Result<Sphere, SceneError> {
    checked_sphere(&fields.map(|value| value as f32))
        .ok_or_else(|| sphere_error(fields, vertex, index, reading))
}

/// The sphere of `numbers` if every one is finite and keeps its field's rule, as
/// [`sphere_number`] checks them. Every field is tested at once, without a branch a field: a
/// check a field, each through its rule's function pointer, was most of the time reading 10^7
/// vertices took. [`sphere_error`] finds which field broke which rule.
#[inline(always)]
fn checked_sphere(numbers: &Numbers) -> Option<Sphere> {
    let &[x, y, z, radius, red, green, blue, specular, reflective] = numbers;
    let finite = numbers
        .iter()
        .fold(true, |all, number| all & number.is_finite());
    let allowed = finite
        & (RADIUS.allows)(radius)
        & (CHANNEL.allows)(red)
        & (CHANNEL.allows)(green)
        & (CHANNEL.allows)(blue)
        & (SPECULAR.allows)(specular)
        & (REFLECTIVE.allows)(reflective);
    allowed.then(|| Sphere {
        center: Vec3::new(x, y, z),
        radius,
        color: Vec3::new(red, green, blue),
        specular: Sphere::specular_from_book(specular),
        reflective,
    })
}

/// The error of the first field of a vertex that breaks its rule, in [`FIELDS`] order: the
/// vertex, the property, what is allowed and the value as the file holds it.
#[cold]
#[inline(never)]
fn sphere_error(fields: &[f64; 9], vertex: &Element, index: u64, reading: &Reading) -> SceneError {
    let rules = [
        None,
        None,
        None,
        Some(&RADIUS),
        Some(&CHANNEL),
        Some(&CHANNEL),
        Some(&CHANNEL),
        Some(&SPECULAR),
        Some(&REFLECTIVE),
    ];
    let (&(field, name), text) = FIELDS
        .iter()
        .zip(rules)
        .find_map(|(named, rule)| {
            let value = fields[named.0 as usize];
            sphere_number(value, rule).err().map(|text| (named, text))
        })
        .expect("a vertex whose fields break no rule is a sphere");
    let value = fields[field as usize];
    let scalar = vertex
        .properties
        .iter()
        .find(|p| p.field == Some(field))
        .map(|p| match p.kind {
            Kind::Scalar(scalar) | Kind::List(_, scalar) => scalar,
        });
    let shown = scalar.map_or_else(|| value.to_string(), |scalar| scalar.show(value));
    reading.error(None, format!("vertex {index}: {name} {text}, got {shown}"))
}

/// Writes `spheres` as a binary little-endian PLY file, with every property SCENES.md defines:
/// colours as `uchar` when they are all whole numbers (what the generators make), else `float`.
/// The reader gives back exactly these spheres.
pub fn write_spheres(spheres: &[Sphere], out: &mut impl std::io::Write) -> std::io::Result<()> {
    let whole = spheres
        .iter()
        .all(|s| s.color.to_array().iter().all(|c| c.fract() == 0.0));
    let color_type = if whole { "uchar" } else { "float" };
    write!(
        out,
        "ply\nformat binary_little_endian 1.0\ncomment spheres for raypack ([[sphere_files]] in SCENES.md)\n\
         element vertex {}\nproperty float x\nproperty float y\nproperty float z\nproperty float radius\n\
         property {color_type} red\nproperty {color_type} green\nproperty {color_type} blue\n\
         property float specular\nproperty float reflective\nend_header\n",
        spheres.len()
    )?;
    let mut record = Vec::with_capacity(36);
    for sphere in spheres {
        record.clear();
        for value in [
            sphere.center.x,
            sphere.center.y,
            sphere.center.z,
            sphere.radius,
        ] {
            record.extend_from_slice(&value.to_le_bytes());
        }
        for channel in sphere.color.to_array() {
            if whole {
                record.push(channel as u8);
            } else {
                record.extend_from_slice(&channel.to_le_bytes());
            }
        }
        for value in [sphere.book_specular(), sphere.reflective] {
            record.extend_from_slice(&value.to_le_bytes());
        }
        out.write_all(&record)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::random::SplitMix64;

    /// A column decoded at once holds, record by record, what the one-value decoding gives the
    /// same bytes, for every type and both byte orders, at an offset inside a wider record.
    #[test]
    fn a_column_decodes_as_each_value_alone_does() {
        let mut random = SplitMix64::new(11);
        let (record, offset, field) = (13, 3, Field::Green);
        let records: Vec<u8> = (0..100 * record).map(|_| random.next_u64() as u8).collect();
        for scalar in [
            Scalar::Char,
            Scalar::UChar,
            Scalar::Short,
            Scalar::UShort,
            Scalar::Int,
            Scalar::UInt,
            Scalar::Float,
            Scalar::Double,
        ] {
            for big_endian in [false, true] {
                let mut numbers = vec![[f32::NAN; 9]; 100];
                decode_column(
                    scalar,
                    big_endian,
                    &records,
                    record,
                    offset,
                    field,
                    &mut numbers,
                );
                for (numbers, bytes) in numbers.iter().zip(records.chunks_exact(record)) {
                    let alone = decode(scalar, &bytes[offset..offset + scalar.bytes()], big_endian);
                    let (got, want) = (numbers[field as usize], alone as f32);
                    assert!(
                        got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()),
                        "{scalar:?}, big endian {big_endian}: {got} for {alone}"
                    );
                    assert!(
                        numbers[Field::Red as usize].is_nan(),
                        "only its field is written"
                    );
                }
            }
        }
    }

    /// Gives its bytes, then fails: a disk that errs part way through a file.
    struct FailingAfter(std::io::Cursor<Vec<u8>>);

    impl Read for FailingAfter {
        fn read(&mut self, buffer: &mut [u8]) -> std::io::Result<usize> {
            match self.0.read(buffer)? {
                0 => Err(std::io::Error::other("the disk failed")),
                read => Ok(read),
            }
        }
    }

    /// `count` binary vertices (x = their index, radius 1, vertex `bad` of radius -1) read
    /// through a reader that fails after `readable` bytes of them.
    fn read_failing(
        count: usize,
        bad: Option<usize>,
        readable: usize,
    ) -> Result<Vec<Sphere>, SceneError> {
        let text = format!(
            "ply\nformat binary_little_endian 1.0\nelement vertex {count}\nproperty float x\nproperty float y\nproperty float z\nproperty float radius\nend_header\n"
        );
        let reading = Reading {
            file: "failing.ply",
        };
        let (_, elements, _) = header(&mut text.as_bytes(), &reading).expect("a header");
        let mut data: Vec<u8> = (0..count)
            .flat_map(|i| {
                let radius = if Some(i) == bad { -1.0f32 } else { 1.0 };
                [i as f32, 0.0, 5.0, radius].map(f32::to_le_bytes)
            })
            .flatten()
            .collect();
        data.truncate(readable);
        let mut input = FailingAfter(std::io::Cursor::new(data));
        let mut spheres = Vec::with_capacity(count);
        let vertex = elements.last().expect("the vertex element");
        binary_vertices(&mut input, false, &reading, vertex, &mut spheres).map(|()| spheres)
    }

    /// The next block is read while the last one is decoded; the errors still come in the
    /// file's order, on any number of threads.
    #[test]
    fn a_bad_vertex_comes_before_a_read_error_after_it() {
        let (block, record) = (BLOCK_VERTICES, 16);
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("a pool");
            pool.install(|| {
                let message = |count, bad, readable| {
                    read_failing(count, bad, readable)
                        .expect_err("an error")
                        .message
                };
                // A bad vertex in a block, the read failing in the next.
                let first = message(block + 100, Some(7), (block + 50) * record);
                assert!(first.contains("vertex 7"), "{threads} threads: {first}");
                let last = message(block + 100, Some(block - 1), block * record + 3);
                assert!(last.contains("vertex 65535"), "{threads} threads: {last}");
                let second = message(2 * block + 100, Some(block), 2 * block * record + 1);
                assert!(
                    second.contains("vertex 65536"),
                    "{threads} threads: {second}"
                );
                // The read failing before any bad vertex, in the first block or the next.
                for (bad, readable) in [(None, block * record + 5), (Some(5), 3 * record)] {
                    let failed = message(block + 100, bad, readable);
                    assert!(
                        failed.contains("the disk failed"),
                        "{threads} threads: {failed}"
                    );
                }
                let spheres = read_failing(2 * block, None, 2 * block * record).expect("spheres");
                assert!(spheres
                    .iter()
                    .enumerate()
                    .all(|(i, s)| s.center.x == i as f32));
                assert_eq!(spheres.len(), 2 * block);
            });
        }
    }
}
