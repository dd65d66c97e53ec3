//! IES LM-63 files.
//!
//! Layout: an optional version line (`IESNA:LM-63-1995`, `IESNA:LM-63-2002`, `IES:LM-63-2019`;
//! none before 1995), keyword lines (`[TEST] ...`), `TILT=NONE`, then whitespace-separated
//! numbers that may span lines: lamps, lumens per lamp (-1: absolute photometry), candela
//! multiplier, vertical and horizontal angle counts, photometric type (1 = C, 2 = B, 3 = A),
//! units, width, length, height; ballast factor, ballast-lamp factor (1995) or "future use"
//! (2002), input watts; the vertical angles; the horizontal angles; then the candela values,
//! one run of vertical values per horizontal angle. Candela values are returned scaled by the
//! multiplier and the ballast factors.

use thiserror::Error;

#[derive(Debug, Error, PartialEq)]
#[error("line {line}: {message}")]
pub struct IesError {
    pub line: usize,
    pub message: String,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PhotometricType {
    A,
    B,
    C,
}

#[derive(Clone, Debug, PartialEq)]
pub struct IesFile {
    /// The version line, if any (`None` for files before LM-63-1995).
    pub version: Option<String>,
    pub photometric_type: PhotometricType,
    /// Ascending vertical angles, degrees.
    pub vertical: Vec<f64>,
    /// Ascending horizontal angles, degrees.
    pub horizontal: Vec<f64>,
    /// Candela, `candela[h][v]`, multiplier and ballast factors applied.
    pub candela: Vec<Vec<f64>>,
}

struct Tokens<'a> {
    items: Vec<(usize, &'a str)>,
    next: usize,
    last_line: usize,
}

impl<'a> Tokens<'a> {
    fn number(&mut self, what: &str) -> Result<f64, IesError> {
        let Some(&(line, tok)) = self.items.get(self.next) else {
            return Err(IesError { line: self.last_line, message: format!("the file ends before {what}") });
        };
        self.next += 1;
        match tok.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(IesError { line, message: format!("{what}: {tok:?} is not a finite number") }),
        }
    }

    fn count(&mut self, what: &str, max: usize) -> Result<usize, IesError> {
        let line = self.items.get(self.next).map(|t| t.0).unwrap_or(self.last_line);
        let v = self.number(what)?;
        if v < 1.0 || v.fract() != 0.0 || v > max as f64 {
            return Err(IesError { line, message: format!("{what} = {v} must be a whole number from 1 to {max}") });
        }
        Ok(v as usize)
    }

    fn line(&self) -> usize {
        self.items.get(self.next).map(|t| t.0).unwrap_or(self.last_line)
    }
}

fn err<T>(line: usize, message: impl Into<String>) -> Result<T, IesError> {
    Err(IesError { line, message: message.into() })
}

/// Parses an IES LM-63 file's text.
pub fn parse(text: &str) -> Result<IesFile, IesError> {
    let lines: Vec<&str> = text.lines().collect();
    let mut version = None;
    let mut tilt_line = None;
    for (i, raw) in lines.iter().enumerate() {
        let l = raw.trim();
        if i == 0 && (l.starts_with("IESNA") || l.starts_with("IES:")) {
            version = Some(l.to_string());
            continue;
        }
        if let Some(rest) = l.strip_prefix("TILT=").or_else(|| l.strip_prefix("TILT =")) {
            let rest = rest.trim();
            if rest != "NONE" {
                return err(i + 1, format!("TILT={rest} is not supported; only TILT=NONE (lamp output independent of tilt)"));
            }
            tilt_line = Some(i);
            break;
        }
    }
    let Some(tilt) = tilt_line else {
        return err(lines.len().max(1), "no TILT= line: an IES LM-63 file needs TILT=NONE before its data");
    };
    let items: Vec<(usize, &str)> = lines
        .iter()
        .enumerate()
        .skip(tilt + 1)
        .flat_map(|(i, l)| l.split(|c: char| c.is_whitespace() || c == ',').filter(|t| !t.is_empty()).map(move |t| (i + 1, t)))
        .collect();
    let mut t = Tokens { items, next: 0, last_line: lines.len().max(1) };
    let lamps_line = t.line();
    let lamps = t.number("the number of lamps")?;
    if lamps <= 0.0 {
        return err(lamps_line, format!("the number of lamps {lamps} must be positive"));
    }
    let lumens_line = t.line();
    let lumens = t.number("the lumens per lamp")?;
    if lumens != -1.0 && lumens <= 0.0 {
        return err(lumens_line, format!("the lumens per lamp {lumens} must be positive, or -1 for absolute photometry"));
    }
    let multiplier_line = t.line();
    let multiplier = t.number("the candela multiplier")?;
    crate::check_factor(multiplier_line, "the candela multiplier", multiplier).map_err(|(line, message)| IesError { line, message })?;
    let n_v = t.count("the number of vertical angles", 100_000)?;
    let n_h = t.count("the number of horizontal angles", 100_000)?;
    let type_line = t.line();
    let photometric_type = match t.number("the photometric type")? {
        v if v == 1.0 => PhotometricType::C,
        v if v == 2.0 => PhotometricType::B,
        v if v == 3.0 => PhotometricType::A,
        v => return err(type_line, format!("photometric type {v} is not 1 (C), 2 (B) or 3 (A)")),
    };
    for what in ["the units type", "the width", "the length", "the height"] {
        t.number(what)?;
    }
    let ballast_line = t.line();
    let ballast = t.number("the ballast factor")?;
    crate::check_factor(ballast_line, "the ballast factor", ballast).map_err(|(line, message)| IesError { line, message })?;
    let ballast_lamp_line = t.line();
    let ballast_lamp = t.number("the ballast-lamp photometric factor (or future use)")?;
    t.number("the input watts")?;
    // LM-63-2002 and later call the second factor "future use" and set it to 1.
    let uses_ballast_lamp = version.as_deref().map(|v| v.contains("1995")).unwrap_or(true);
    if uses_ballast_lamp {
        crate::check_factor(ballast_lamp_line, "the ballast-lamp photometric factor", ballast_lamp)
            .map_err(|(line, message)| IesError { line, message })?;
    }
    let factor = multiplier * ballast * if uses_ballast_lamp { ballast_lamp } else { 1.0 };
    let mut angles = |n: usize, what: &str| -> Result<Vec<f64>, IesError> {
        let line = t.line();
        let v: Vec<f64> = (0..n).map(|i| t.number(&format!("{what} angle {}", i + 1))).collect::<Result<_, _>>()?;
        if v.windows(2).any(|w| w[1] <= w[0]) {
            return err(line, format!("the {what} angles are not strictly increasing"));
        }
        if v.iter().any(|a| a.abs() > 360.0) {
            return err(line, format!("a {what} angle is beyond ±360°"));
        }
        Ok(v)
    };
    let vertical = angles(n_v, "vertical")?;
    let horizontal = angles(n_h, "horizontal")?;
    let mut candela = Vec::with_capacity(n_h);
    for h in 0..n_h {
        let mut row = Vec::with_capacity(n_v);
        for v in 0..n_v {
            let line = t.line();
            let c = t.number(&format!("candela value {} of horizontal angle {}", v + 1, h + 1))?;
            if c < 0.0 {
                return err(line, format!("candela value {c} is negative"));
            }
            crate::check_candela(line, c * factor).map_err(|(line, message)| IesError { line, message })?;
            row.push(c * factor);
        }
        candela.push(row);
    }
    if t.next < t.items.len() {
        let (line, tok) = t.items[t.next];
        return err(line, format!("unexpected {tok:?} after the last candela value (the angle counts say {n_v} × {n_h})"));
    }
    Ok(IesFile { version, photometric_type, vertical, horizontal, candela })
}

impl IesFile {
    /// Intensity (cd) at horizontal angle `h` and vertical angle `v` (degrees), bilinear in the
    /// grid, completed by the file's symmetry: one horizontal angle is rotational symmetry;
    /// type C horizontals ending at 90° or 180° mirror into the full circle, and 90…270° mirror
    /// about the C90–C270 plane; type A/B
    /// horizontals (or verticals) starting at 0 mirror into negative angles.
    pub fn intensity(&self, h: f64, v: f64) -> f64 {
        let h = self.fold_horizontal(h);
        let v = match self.photometric_type {
            PhotometricType::C => v.clamp(0.0, 180.0),
            _ if self.vertical[0] >= 0.0 => v.abs(),
            _ => v,
        };
        let (hi, hf) = crate::locate(&self.horizontal, h);
        let (vi, vf) = crate::locate(&self.vertical, v);
        let at = |i: usize, j: usize| self.candela[i.min(self.horizontal.len() - 1)][j.min(self.vertical.len() - 1)];
        let lo = at(hi, vi) * (1.0 - vf) + at(hi, vi + 1) * vf;
        let up = at(hi + 1, vi) * (1.0 - vf) + at(hi + 1, vi + 1) * vf;
        lo * (1.0 - hf) + up * hf
    }

    fn fold_horizontal(&self, h: f64) -> f64 {
        let last = *self.horizontal.last().expect("at least one angle");
        if self.horizontal.len() == 1 {
            return self.horizontal[0];
        }
        match self.photometric_type {
            PhotometricType::C => {
                let h = h.rem_euclid(360.0);
                if self.horizontal[0] >= 90.0 && last <= 270.0 {
                    // Lateral symmetry about the plane C90–C270: C ↦ 180 - C, into [90, 270].
                    if (90.0..=270.0).contains(&h) {
                        h
                    } else {
                        (540.0 - h).rem_euclid(360.0)
                    }
                } else if last <= 90.0 {
                    // Quadrant symmetry: fold into [0, 90].
                    let h = if h > 180.0 { 360.0 - h } else { h };
                    if h > 90.0 {
                        180.0 - h
                    } else {
                        h
                    }
                } else if last <= 180.0 {
                    if h > 180.0 {
                        360.0 - h
                    } else {
                        h
                    }
                } else {
                    h
                }
            }
            _ if self.horizontal[0] >= 0.0 => h.abs(),
            _ => h,
        }
    }
}
