//! Horizontal metrics of the embedded TrueType font (advance widths, left side bearings,
//! pair kerning, cap height and descent), read from its `head`, `hhea`, `hmtx`, `cmap`, `kern`
//! and `OS/2` tables. Text layout needs them because plotters' `ab_glyph` renderer places each
//! glyph without its left side bearing; [`super::text`] positions glyphs one by one instead.

use std::collections::HashMap;

/// The metrics needed to lay out a line of text, in font units.
#[derive(Clone, Debug)]
pub(crate) struct FontMetrics {
    /// Ascender minus descender (`hhea`): the font units that make one "pixel size" in
    /// plotters/ab_glyph, whose size is the line height.
    pub height_units: f64,
    /// Height of capital letters above the baseline.
    pub cap_height: f64,
    /// Depth of descenders below the baseline (positive).
    pub descent: f64,
    advances: Vec<u16>,
    bearings: Vec<i16>,
    segments: Vec<Segment>,
    kerning: HashMap<(u16, u16), i16>,
}

/// One segment of a `cmap` format-4 subtable.
#[derive(Clone, Debug)]
struct Segment {
    start: u16,
    end: u16,
    delta: u16,
    /// Byte offset of the segment's `idRangeOffset` entry in the font, and its value.
    range_offset_at: usize,
    range_offset: u16,
}

/// Big-endian reads that fail instead of panicking on a truncated font.
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn u16(&self, at: usize) -> Result<u16, String> {
        self.0
            .get(at..at + 2)
            .map(|b| u16::from_be_bytes([b[0], b[1]]))
            .ok_or_else(|| format!("font truncated at {at}"))
    }
    fn i16(&self, at: usize) -> Result<i16, String> {
        Ok(self.u16(at)? as i16)
    }
    fn u32(&self, at: usize) -> Result<u32, String> {
        Ok((u32::from(self.u16(at)?) << 16) | u32::from(self.u16(at + 2)?))
    }
}

impl FontMetrics {
    /// Reads the metrics of a TrueType font file.
    pub fn parse(font: &[u8]) -> Result<FontMetrics, String> {
        let b = Bytes(font);
        let n_tables = b.u16(4)? as usize;
        let mut tables = HashMap::new();
        for i in 0..n_tables {
            let record = 12 + 16 * i;
            let tag = font.get(record..record + 4).ok_or("font truncated in the table directory")?;
            tables.insert(tag.to_vec(), b.u32(record + 8)? as usize);
        }
        let table = |tag: &[u8]| {
            tables
                .get(tag)
                .copied()
                .ok_or_else(|| format!("font has no {} table", String::from_utf8_lossy(tag)))
        };
        let head = table(b"head")?;
        let units_per_em = f64::from(b.u16(head + 18)?);
        let hhea = table(b"hhea")?;
        let ascender = f64::from(b.i16(hhea + 4)?);
        let descender = f64::from(b.i16(hhea + 6)?);
        let n_metrics = b.u16(hhea + 34)? as usize;
        let n_glyphs = b.u16(table(b"maxp")? + 4)? as usize;

        let hmtx = table(b"hmtx")?;
        let mut advances = Vec::with_capacity(n_glyphs);
        let mut bearings = Vec::with_capacity(n_glyphs);
        for g in 0..n_glyphs {
            if g < n_metrics {
                advances.push(b.u16(hmtx + 4 * g)?);
                bearings.push(b.i16(hmtx + 4 * g + 2)?);
            } else {
                advances.push(*advances.last().unwrap_or(&0));
                bearings.push(b.i16(hmtx + 4 * n_metrics + 2 * (g - n_metrics))?);
            }
        }

        // Cap height from OS/2 version >= 2, else a typical 0.73 em.
        let cap_height = match tables.get(&b"OS/2"[..]) {
            Some(&os2) if b.u16(os2)? >= 2 => f64::from(b.i16(os2 + 88)?),
            _ => 0.73 * units_per_em,
        };

        Ok(FontMetrics {
            height_units: ascender - descender,
            cap_height,
            descent: -descender,
            advances,
            bearings,
            segments: Self::parse_cmap(&b, table(b"cmap")?)?,
            kerning: match tables.get(&b"kern"[..]) {
                Some(&kern) => Self::parse_kern(&b, kern)?,
                None => HashMap::new(),
            },
        })
    }

    /// The segments of the Unicode BMP (platform 3, encoding 1, format 4) subtable.
    fn parse_cmap(b: &Bytes<'_>, cmap: usize) -> Result<Vec<Segment>, String> {
        let n = b.u16(cmap + 2)? as usize;
        for i in 0..n {
            let (platform, encoding) = (b.u16(cmap + 4 + 8 * i)?, b.u16(cmap + 6 + 8 * i)?);
            let sub = cmap + b.u32(cmap + 8 + 8 * i)? as usize;
            if platform != 3 || encoding != 1 || b.u16(sub)? != 4 {
                continue;
            }
            let seg_count = b.u16(sub + 6)? as usize / 2;
            let ends = sub + 14;
            let starts = ends + 2 * seg_count + 2;
            let deltas = starts + 2 * seg_count;
            let offsets = deltas + 2 * seg_count;
            return (0..seg_count)
                .map(|s| {
                    Ok(Segment {
                        start: b.u16(starts + 2 * s)?,
                        end: b.u16(ends + 2 * s)?,
                        delta: b.u16(deltas + 2 * s)?,
                        range_offset_at: offsets + 2 * s,
                        range_offset: b.u16(offsets + 2 * s)?,
                    })
                })
                .collect();
        }
        Err("font has no Unicode BMP (3, 1, format 4) character map".into())
    }

    /// The pairs of the horizontal format-0 subtables of a legacy `kern` table.
    fn parse_kern(b: &Bytes<'_>, kern: usize) -> Result<HashMap<(u16, u16), i16>, String> {
        let mut pairs = HashMap::new();
        if b.u16(kern)? != 0 {
            return Ok(pairs);
        }
        let mut sub = kern + 4;
        for _ in 0..b.u16(kern + 2)? {
            let (length, coverage) = (b.u16(sub + 2)? as usize, b.u16(sub + 4)?);
            if coverage & 1 == 1 && coverage >> 8 == 0 {
                for p in 0..b.u16(sub + 6)? as usize {
                    let at = sub + 14 + 6 * p;
                    pairs.insert((b.u16(at)?, b.u16(at + 2)?), b.i16(at + 4)?);
                }
            }
            sub += length;
        }
        Ok(pairs)
    }

    /// Glyph index of a character (0, the missing glyph, when the font lacks it).
    pub fn glyph(&self, font: &[u8], c: char) -> u16 {
        let Ok(code) = u16::try_from(u32::from(c)) else { return 0 };
        let Some(seg) = self.segments.iter().find(|s| s.end >= code) else { return 0 };
        if seg.start > code {
            return 0;
        }
        if seg.range_offset == 0 {
            return code.wrapping_add(seg.delta);
        }
        let at = seg.range_offset_at + seg.range_offset as usize + 2 * (code - seg.start) as usize;
        match Bytes(font).u16(at) {
            Ok(0) | Err(_) => 0,
            Ok(g) => g.wrapping_add(seg.delta),
        }
    }

    /// Advance width of a glyph.
    pub fn advance(&self, glyph: u16) -> f64 {
        f64::from(self.advances.get(glyph as usize).copied().unwrap_or(0))
    }

    /// Left side bearing of a glyph.
    pub fn bearing(&self, glyph: u16) -> f64 {
        f64::from(self.bearings.get(glyph as usize).copied().unwrap_or(0))
    }

    /// Kerning between two consecutive glyphs (usually negative or zero).
    pub fn kern(&self, left: u16, right: u16) -> f64 {
        f64::from(self.kerning.get(&(left, right)).copied().unwrap_or(0))
    }
}

#[cfg(test)]
mod tests {
    use super::super::font::DEJAVU_SANS;
    use super::*;

    #[test]
    fn dejavu_metrics_are_read() {
        let m = FontMetrics::parse(DEJAVU_SANS).unwrap();
        assert_eq!(m.height_units, 1901.0 + 483.0);
        assert!(m.cap_height > 1300.0 && m.cap_height < 1600.0, "{}", m.cap_height);
        let (a, v, sigma) = (m.glyph(DEJAVU_SANS, 'A'), m.glyph(DEJAVU_SANS, 'V'), m.glyph(DEJAVU_SANS, 'σ'));
        assert!(a != 0 && v != 0 && sigma != 0);
        assert_eq!(m.glyph(DEJAVU_SANS, '\u{e000}'), 0);
        // Digits share one advance; 'A' then 'V' kerns tighter.
        let digits: Vec<f64> = "0123456789".chars().map(|c| m.advance(m.glyph(DEJAVU_SANS, c))).collect();
        assert!(digits.iter().all(|&w| w == digits[0] && w > 0.0));
        assert!(m.kern(a, v) < 0.0);
        assert!(m.bearing(m.glyph(DEJAVU_SANS, 'n')) > m.bearing(m.glyph(DEJAVU_SANS, 'o')));
    }

    #[test]
    fn truncated_fonts_are_errors() {
        assert!(FontMetrics::parse(&DEJAVU_SANS[..100]).is_err());
        assert!(FontMetrics::parse(&[]).is_err());
    }
}
