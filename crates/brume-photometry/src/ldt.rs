//! EULUMDAT (`.ldt`) files.
//!
//! A line-oriented format: 26 header lines (identification, type indicator `Ityp`, symmetry
//! indicator `Isym` 0–4, the number `Mc` and spacing of C planes, the number `Ng` and spacing of
//! γ angles, names, dimensions, flux fractions, the conversion factor, the tilt, the number `n`
//! of lamp sets), then `n` lines each of lamp counts, lamp types, lamp fluxes (lm), colour
//! temperatures, colour rendering and wattages, ten direct ratios, `Mc` C angles, `Ng` γ
//! angles, and the intensities in cd per 1000 lm, one run of `Ng` values per stored C plane.
//! How many C planes are stored depends on the symmetry:
//!
//! | Isym | symmetry | stored planes |
//! |---|---|---|
//! | 0 | none | all `Mc`, C = 0 … 360 |
//! | 1 | about the vertical axis | 1 |
//! | 2 | about the plane C0–C180 | `Mc/2 + 1`, C = 0 … 180 |
//! | 3 | about the plane C90–C270 | `Mc/2 + 1`, C = 90 … 270 |
//! | 4 | about both planes | `Mc/4 + 1`, C = 0 … 90 |
//!
//! Candela are the stored values × the first lamp set's flux / 1000 × the conversion factor.
//! Numbers may use a decimal comma. Numeric data may be split over lines or share them (real
//! files do both); the header lines are taken one per line, as the format defines them.

use thiserror::Error;

#[derive(Debug, Error, PartialEq)]
#[error("line {line}: {message}")]
pub struct LdtError {
    pub line: usize,
    pub message: String,
}

#[derive(Clone, Debug, PartialEq)]
pub struct LdtFile {
    pub name: String,
    /// 0–4, see the module's table.
    pub symmetry: u8,
    /// The C angles of all `Mc` planes, degrees (ascending).
    pub c_angles: Vec<f64>,
    /// γ angles, degrees (ascending, 0 = nadir).
    pub gamma: Vec<f64>,
    /// The C angles of the stored planes.
    pub stored_c: Vec<f64>,
    /// Candela, `candela[stored plane][γ]`, flux and conversion factor applied.
    pub candela: Vec<Vec<f64>>,
}

fn err<T>(line: usize, message: impl Into<String>) -> Result<T, LdtError> {
    Err(LdtError { line, message: message.into() })
}

fn number(line: usize, tok: &str, what: &str) -> Result<f64, LdtError> {
    let t = tok.trim();
    let t = if t.contains('.') { t.to_string() } else { t.replace(',', ".") };
    match t.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => err(line, format!("{what}: {tok:?} is not a finite number")),
    }
}

fn count(line: usize, tok: &str, what: &str, lo: usize, hi: usize) -> Result<usize, LdtError> {
    let v = number(line, tok, what)?;
    if v.fract() != 0.0 || v < lo as f64 || v > hi as f64 {
        return err(line, format!("{what} = {v} must be a whole number from {lo} to {hi}"));
    }
    Ok(v as usize)
}

/// Parses an EULUMDAT file's text.
pub fn parse(text: &str) -> Result<LdtFile, LdtError> {
    let lines: Vec<&str> = text.lines().collect();
    let header = |i: usize, what: &str| -> Result<&str, LdtError> {
        lines.get(i).copied().ok_or_else(|| LdtError {
            line: lines.len().max(1),
            message: format!("the file ends before line {} ({what}); an EULUMDAT header has 26 lines", i + 1),
        })
    };
    let name = header(8, "the luminaire name")?.trim().to_string();
    count(2, header(1, "the type indicator Ityp")?, "the type indicator Ityp", 0, 3)?;
    let symmetry = count(3, header(2, "the symmetry indicator Isym")?, "the symmetry indicator Isym", 0, 4)? as u8;
    let mc = count(4, header(3, "the number of C planes Mc")?, "the number of C planes Mc", 1, 3600)?;
    number(5, header(4, "the C-plane spacing Dc")?, "the C-plane spacing Dc")?;
    let ng = count(6, header(5, "the number of γ angles Ng")?, "the number of γ angles Ng", 1, 3600)?;
    number(7, header(6, "the γ spacing Dg")?, "the γ spacing Dg")?;
    for (i, what) in [
        (12, "the luminaire length or diameter"),
        (13, "the luminaire width"),
        (14, "the luminaire height"),
        (15, "the luminous area's length or diameter"),
        (16, "the luminous area's width"),
        (17, "the luminous area's height at C0"),
        (18, "the luminous area's height at C90"),
        (19, "the luminous area's height at C180"),
        (20, "the luminous area's height at C270"),
        (21, "the downward flux fraction"),
        (22, "the light output ratio"),
        (24, "the tilt during measurement"),
    ] {
        number(i + 1, header(i, what)?, what)?;
    }
    let factor_line = 24;
    let factor = number(factor_line, header(23, "the conversion factor")?, "the conversion factor")?;
    crate::check_factor(factor_line, "the conversion factor", factor).map_err(|(line, message)| LdtError { line, message })?;
    let sets = count(26, header(25, "the number of lamp sets")?, "the number of lamp sets n", 1, 20)?;
    // n lines each of: lamp count, lamp type, flux, colour temperature, colour rendering, watts.
    let set_line = |field: usize, set: usize| 26 + field * sets + set;
    let flux_line = set_line(2, 0);
    let flux = number(flux_line + 1, header(flux_line, "the first lamp set's flux")?, "the first lamp set's luminous flux (lm)")?;
    if !(flux > 0.0) {
        return err(flux_line + 1, format!("the luminous flux {flux} lm must be positive (candela are given per 1000 lm of it)"));
    }
    header(set_line(5, sets - 1), "the lamp data (counts, types, fluxes, colour temperatures, colour rendering, watts)")?;
    for set in 0..sets {
        let l = set_line(0, set);
        number(l + 1, header(l, "the lamp count")?, "the number of lamps")?;
    }
    let data_start = 26 + 6 * sets;
    // Numeric data from here on, each token with its (1-based) line.
    let tokens: Vec<(usize, &str)> = lines
        .iter()
        .enumerate()
        .skip(data_start)
        .flat_map(|(i, l)| l.split(|c: char| c.is_whitespace() || c == ';').filter(|t| !t.is_empty()).map(move |t| (i + 1, t)))
        .collect();
    let mut next = 0;
    let last_line = lines.len().max(1);
    let mut take = |what: String| -> Result<(usize, f64), LdtError> {
        let Some(&(line, tok)) = tokens.get(next) else {
            return err(last_line, format!("the file ends before {what}"));
        };
        next += 1;
        Ok((line, number(line, tok, &what)?))
    };
    for k in 0..10 {
        take(format!("direct ratio {}", k + 1))?;
    }
    let mut angles = |n: usize, what: &str, hi: f64| -> Result<Vec<f64>, LdtError> {
        let mut v: Vec<f64> = Vec::with_capacity(n);
        for k in 0..n {
            let (line, a) = take(format!("{what} angle {}", k + 1))?;
            if !(0.0..=hi).contains(&a) {
                return err(line, format!("{what} angle {a} is outside 0..{hi}°"));
            }
            if v.last().is_some_and(|&prev| a <= prev) {
                return err(line, format!("the {what} angles are not strictly increasing ({a} after {})", v[k - 1]));
            }
            v.push(a);
        }
        Ok(v)
    };
    let c_angles = angles(mc, "C", 360.0)?;
    let gamma = angles(ng, "γ", 180.0)?;
    let (lo, hi) = match symmetry {
        0 => (0.0, 360.0),
        1 => (0.0, 0.0),
        2 => (0.0, 180.0),
        3 => (90.0, 270.0),
        _ => (0.0, 90.0),
    };
    let stored_c: Vec<f64> = if symmetry == 1 { vec![0.0] } else { c_angles.iter().copied().filter(|&c| c >= lo && c <= hi).collect() };
    if stored_c.is_empty() || (symmetry >= 2 && (stored_c[0] != lo || *stored_c.last().unwrap() != hi)) {
        return err(
            4,
            format!("symmetry indicator {symmetry} stores the C planes {lo}..{hi}°, but the C angles do not run from {lo} to {hi}"),
        );
    }
    let scale = flux / 1000.0 * factor;
    let mut candela = Vec::with_capacity(stored_c.len());
    for &c in &stored_c {
        let mut row = Vec::with_capacity(ng);
        for g in &gamma {
            let (line, v) = take(format!("the intensity at C = {c}°, γ = {g}°"))?;
            if v < 0.0 {
                return err(line, format!("intensity {v} cd/klm is negative"));
            }
            crate::check_candela(line, v * scale).map_err(|(line, message)| LdtError { line, message })?;
            row.push(v * scale);
        }
        candela.push(row);
    }
    if let Some(&(line, tok)) = tokens.get(next) {
        return err(
            line,
            format!("unexpected {tok:?} after the last intensity ({} planes × {ng} angles for symmetry {symmetry})", stored_c.len()),
        );
    }
    Ok(LdtFile { name, symmetry, c_angles, gamma, stored_c, candela })
}

impl LdtFile {
    /// Intensity (cd) at C angle `c` and γ (degrees), bilinear between stored planes and angles,
    /// completed by the file's symmetry; γ outside the measured range is clamped to it.
    pub fn intensity(&self, c: f64, gamma: f64) -> f64 {
        let c = c.rem_euclid(360.0);
        let c = match self.symmetry {
            1 => 0.0,
            2 if c > 180.0 => 360.0 - c,
            // Mirror about the plane C90–C270: C ↦ 180 - C, into [90, 270].
            3 if !(90.0..=270.0).contains(&c) => (540.0 - c).rem_euclid(360.0),
            4 => {
                let c = if c > 180.0 { 360.0 - c } else { c };
                if c > 90.0 {
                    180.0 - c
                } else {
                    c
                }
            }
            _ => c,
        };
        // With no symmetry the planes wrap from the last one back to C = 0 (= 360).
        let (planes, rows): (Vec<f64>, Vec<&Vec<f64>>) = if self.symmetry == 0 && *self.stored_c.last().unwrap() < 360.0 {
            (self.stored_c.iter().copied().chain([360.0]).collect(), self.candela.iter().chain([&self.candela[0]]).collect())
        } else {
            (self.stored_c.clone(), self.candela.iter().collect())
        };
        let (ci, cf) = crate::locate(&planes, c);
        let (gi, gf) = crate::locate(&self.gamma, gamma);
        let at = |i: usize, j: usize| rows[i.min(rows.len() - 1)][j.min(self.gamma.len() - 1)];
        let lo = at(ci, gi) * (1.0 - gf) + at(ci, gi + 1) * gf;
        let up = at(ci + 1, gi) * (1.0 - gf) + at(ci + 1, gi + 1) * gf;
        lo * (1.0 - cf) + up * cf
    }
}
