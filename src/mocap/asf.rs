//! ASF reader: text to a validated [`Skeleton`], every error with its line and column.

use super::error::{ParseError, ParseErrorKind};
use super::lines::{COMMENT_LINE_OVERHEAD, LineReader, parse_number, tokens, truncate_for_message};
use super::options::ReadOptions;
use super::skeleton::{AngleUnit, AxisOrder, Bone, Dof, Root, Skeleton, Units};
use std::collections::HashMap;
use std::io::BufRead;

/// Parses an ASF skeleton from any buffered reader.
pub fn parse_asf<R: BufRead>(reader: R, options: &ReadOptions) -> Result<Skeleton, ParseError> {
    AsfParser::default().run(LineReader::new(reader, options))
}

/// Parses an ASF skeleton held in a string.
pub fn parse_asf_str(text: &str) -> Result<Skeleton, ParseError> {
    parse_asf(text.as_bytes(), &ReadOptions::default())
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
enum Section {
    #[default]
    None,
    Units,
    Documentation,
    Root,
    BoneData,
    Hierarchy,
}

/// A bone block being read, with the lines of its fields for later errors.
#[derive(Default)]
struct BoneDraft {
    begin_line: usize,
    id: Option<i64>,
    name: Option<(String, usize, usize)>,
    direction: Option<[f64; 3]>,
    length: Option<f64>,
    axis: Option<([f64; 3], AxisOrder)>,
    dofs: Vec<Dof>,
    limits: Vec<(f64, f64)>,
    limits_line: Option<usize>,
    limits_open: Option<LimitsCursor>,
    bodymass: Option<f64>,
    cofmass: Option<f64>,
}

/// Progress through a `(min max)` list that may span lines.
#[derive(Default, Clone, Copy)]
struct LimitsCursor {
    inside: bool,
    pending: [f64; 2],
    count: usize,
}

#[derive(Default)]
struct AsfParser {
    seen: Vec<Section>,
    version: Option<String>,
    name: Option<String>,
    units: Units,
    documentation: Vec<String>,
    documentation_bytes: usize,
    root_order: Option<Vec<Dof>>,
    root_axis: Option<AxisOrder>,
    root_position: [f64; 3],
    root_orientation: [f64; 3],
    bones: Vec<Bone>,
    draft: Option<BoneDraft>,
    hierarchy_open: bool,
    hierarchy_closed: bool,
    hierarchy_line: usize,
    parent_of: HashMap<usize, (Option<usize>, usize)>,
    /// Bone index by name, so that lookups stay linear in the number of bones.
    bone_by_name: HashMap<String, usize>,
}

impl AsfParser {
    fn run<R: BufRead>(mut self, mut lines: LineReader<R>) -> Result<Skeleton, ParseError> {
        let mut section = Section::None;
        let max_comment_bytes = lines.max_comment_bytes();
        while let Some((number, line)) = lines.next_text_line()? {
            let trimmed = line.trim();
            if trimmed.is_empty() || trimmed.starts_with('#') {
                continue;
            }
            let located = |kind: ParseErrorKind, column: usize| {
                ParseError::at_line(number, kind).with_column(column)
            };
            let toks: Vec<(usize, &str)> = tokens(line).collect();
            let (column, first) = toks[0];
            if first.starts_with(':') {
                section = self
                    .open_section(first, &toks[1..], number)
                    .map_err(|kind| located(kind, column))?;
                continue;
            }
            match section {
                Section::None => {
                    return Err(located(
                        ParseErrorKind::Unexpected {
                            expected: "a `:` section keyword".into(),
                            found: truncate_for_message(first),
                        },
                        column,
                    ));
                }
                Section::Units => self.units_line(&toks).map_err(|(k, c)| located(k, c))?,
                Section::Documentation => {
                    self.documentation_bytes += trimmed.len() + COMMENT_LINE_OVERHEAD;
                    if self.documentation_bytes > max_comment_bytes {
                        return Err(ParseError::at_line(
                            number,
                            ParseErrorKind::CommentsTooLarge {
                                limit: max_comment_bytes,
                            },
                        ));
                    }
                    self.documentation.push(trimmed.to_string());
                }
                Section::Root => self.root_line(&toks).map_err(|(k, c)| located(k, c))?,
                Section::BoneData if self.draft.is_some() && first.eq_ignore_ascii_case("end") => {
                    let draft = self.draft.take().unwrap_or_default();
                    self.close_bone(draft, number, column)?;
                }
                Section::BoneData => self
                    .bone_line(&toks, number)
                    .map_err(|(k, c)| located(k, c))?,
                Section::Hierarchy => self
                    .hierarchy_line(&toks, number)
                    .map_err(|(k, c)| located(k, c))?,
            }
        }
        self.finish(lines.line_number())
    }

    fn open_section(
        &mut self,
        keyword: &str,
        rest: &[(usize, &str)],
        number: usize,
    ) -> Result<Section, ParseErrorKind> {
        if let Some(draft) = &self.draft {
            return Err(ParseErrorKind::Unexpected {
                expected: format!(
                    "`end` closing the bone block begun on line {}",
                    draft.begin_line
                ),
                found: truncate_for_message(keyword),
            });
        }
        if self.hierarchy_open && !self.hierarchy_closed {
            return Err(ParseErrorKind::Unexpected {
                expected: "`end` closing `:hierarchy`".into(),
                found: truncate_for_message(keyword),
            });
        }
        let lower = keyword.to_ascii_lowercase();
        let section = match lower.as_str() {
            ":version" => {
                self.version = Some(join_rest(rest));
                Section::None
            }
            ":name" => {
                self.name = Some(join_rest(rest));
                Section::None
            }
            ":units" => Section::Units,
            ":documentation" => Section::Documentation,
            ":root" => Section::Root,
            ":bonedata" => Section::BoneData,
            ":hierarchy" => {
                self.hierarchy_line = number;
                Section::Hierarchy
            }
            _ => {
                return Err(ParseErrorKind::UnknownKeyword {
                    keyword: truncate_for_message(keyword),
                });
            }
        };
        let marker = match lower.as_str() {
            ":version" => Section::None,
            ":name" => Section::None,
            _ => section,
        };
        if marker != Section::None {
            if self.seen.contains(&marker) {
                return Err(ParseErrorKind::DuplicateKeyword { keyword: lower });
            }
            self.seen.push(marker);
        }
        Ok(section)
    }

    fn units_line(&mut self, toks: &[(usize, &str)]) -> Result<(), (ParseErrorKind, usize)> {
        let (column, key) = toks[0];
        let (value_column, value) = expect_value(toks, key)?;
        match key.to_ascii_lowercase().as_str() {
            "mass" => self.units.mass = parse_value(value, value_column, "units mass")?,
            "length" => {
                let length = parse_value(value, value_column, "units length")?;
                if length <= 0.0 {
                    return Err((
                        ParseErrorKind::Unexpected {
                            expected: "a positive length multiplier".into(),
                            found: truncate_for_message(value),
                        },
                        value_column,
                    ));
                }
                self.units.length = length;
            }
            "angle" => {
                self.units.angle = match value.to_ascii_lowercase().as_str() {
                    "deg" | "degree" | "degrees" => AngleUnit::Degrees,
                    "rad" | "radian" | "radians" => AngleUnit::Radians,
                    _ => {
                        return Err((
                            ParseErrorKind::UnknownUnit {
                                what: "angle",
                                token: truncate_for_message(value),
                            },
                            value_column,
                        ));
                    }
                }
            }
            _ => return Err((unknown_keyword(key), column)),
        }
        Ok(())
    }

    fn root_line(&mut self, toks: &[(usize, &str)]) -> Result<(), (ParseErrorKind, usize)> {
        let (column, key) = toks[0];
        match key.to_ascii_lowercase().as_str() {
            "order" => {
                let mut order = Vec::new();
                for &(c, token) in &toks[1..] {
                    let dof = Dof::parse(token).ok_or_else(|| {
                        (
                            ParseErrorKind::UnknownDof {
                                token: truncate_for_message(token),
                            },
                            c,
                        )
                    })?;
                    order.push(dof);
                }
                let mut sorted = order.clone();
                sorted.sort();
                sorted.dedup();
                let complete = sorted.len() == 6 && order.len() == 6 && !sorted.contains(&Dof::L);
                if !complete {
                    return Err((
                        ParseErrorKind::BadRootOrder {
                            found: truncate_for_message(&join_rest(&toks[1..])),
                        },
                        column,
                    ));
                }
                self.root_order = Some(order);
            }
            "axis" => {
                let (c, token) = expect_value(toks, key)?;
                self.root_axis = Some(axis_order(token, c)?);
            }
            "position" => self.root_position = triple(toks, "root position")?,
            "orientation" => self.root_orientation = triple(toks, "root orientation")?,
            _ => return Err((unknown_keyword(key), column)),
        }
        Ok(())
    }

    fn bone_line(
        &mut self,
        toks: &[(usize, &str)],
        number: usize,
    ) -> Result<(), (ParseErrorKind, usize)> {
        let (column, key) = toks[0];
        let lower = key.to_ascii_lowercase();
        let Some(draft) = self.draft.as_mut() else {
            if lower == "begin" {
                self.draft = Some(BoneDraft {
                    begin_line: number,
                    ..BoneDraft::default()
                });
                return Ok(());
            }
            return Err((
                ParseErrorKind::Unexpected {
                    expected: "`begin` of a bone block".into(),
                    found: truncate_for_message(key),
                },
                column,
            ));
        };
        // A `(` line, or any line while a pair is open, continues `limits`: pairs may span lines.
        if key.starts_with('(') || draft.limits_open.is_some_and(|cursor| cursor.inside) {
            let Some(cursor) = draft.limits_open.as_mut() else {
                return Err((
                    ParseErrorKind::BadLimits {
                        reason: "a `(` line outside `limits`".into(),
                    },
                    column,
                ));
            };
            return read_limits(toks, cursor, &mut draft.limits);
        }
        if let Some(cursor) = draft.limits_open.take()
            && cursor.inside
        {
            return Err((
                ParseErrorKind::BadLimits {
                    reason: "a `(` pair is not closed".into(),
                },
                column,
            ));
        }
        match lower.as_str() {
            "id" => {
                let (c, value) = expect_value(toks, key)?;
                let id = value.parse::<i64>().map_err(|_| {
                    (
                        ParseErrorKind::ExpectedNumber {
                            what: "bone id".into(),
                            found: truncate_for_message(value),
                        },
                        c,
                    )
                })?;
                draft.id = Some(id);
            }
            "name" => {
                let (c, value) = expect_value(toks, key)?;
                draft.name = Some((value.to_string(), number, c));
            }
            "direction" => draft.direction = Some(triple(toks, "bone direction")?),
            "length" => {
                let (c, value) = expect_value(toks, key)?;
                let length = parse_value(value, c, "bone length")?;
                if length < 0.0 {
                    return Err((
                        ParseErrorKind::Unexpected {
                            expected: "a bone length of at least 0".into(),
                            found: truncate_for_message(value),
                        },
                        c,
                    ));
                }
                draft.length = Some(length);
            }
            "axis" => {
                if toks.len() != 5 {
                    return Err((
                        ParseErrorKind::WrongCount {
                            what: "bone axis (three angles and an order such as XYZ)".into(),
                            expected: 4,
                            found: toks.len() - 1,
                        },
                        column,
                    ));
                }
                let angles = triple(&toks[..4], "bone axis")?;
                let (c, token) = toks[4];
                draft.axis = Some((angles, axis_order(token, c)?));
            }
            "dof" => {
                for &(c, token) in &toks[1..] {
                    let dof = Dof::parse(token).ok_or_else(|| {
                        (
                            ParseErrorKind::UnknownDof {
                                token: truncate_for_message(token),
                            },
                            c,
                        )
                    })?;
                    if draft.dofs.contains(&dof) {
                        return Err((
                            ParseErrorKind::Unexpected {
                                expected: "each dof once".into(),
                                found: token.to_string(),
                            },
                            c,
                        ));
                    }
                    draft.dofs.push(dof);
                }
            }
            "limits" => {
                draft.limits_line = Some(number);
                let mut cursor = LimitsCursor::default();
                read_limits(&toks[1..], &mut cursor, &mut draft.limits)?;
                draft.limits_open = Some(cursor);
            }
            "bodymass" => {
                let (c, value) = expect_value(toks, key)?;
                draft.bodymass = Some(parse_value(value, c, "bodymass")?);
            }
            "cofmass" => {
                let (c, value) = expect_value(toks, key)?;
                draft.cofmass = Some(parse_value(value, c, "cofmass")?);
            }
            "begin" => {
                return Err((
                    ParseErrorKind::Unexpected {
                        expected: format!(
                            "`end` of the bone block begun on line {}",
                            draft.begin_line
                        ),
                        found: "begin".into(),
                    },
                    column,
                ));
            }
            _ => return Err((unknown_keyword(key), column)),
        }
        Ok(())
    }

    fn close_bone(
        &mut self,
        draft: BoneDraft,
        number: usize,
        column: usize,
    ) -> Result<(), ParseError> {
        let missing = |field| {
            ParseError::at_line(
                number,
                ParseErrorKind::MissingField {
                    block: format!("bone block begun on line {}", draft.begin_line),
                    field,
                },
            )
            .with_column(column)
        };
        let (name, name_line, name_column) = draft.name.clone().ok_or_else(|| missing("name"))?;
        let direction = draft.direction.ok_or_else(|| missing("direction"))?;
        let length = draft.length.ok_or_else(|| missing("length"))?;
        let (axis, axis_order) = draft.axis.unwrap_or(([0.0; 3], AxisOrder::XYZ));
        if self.bone_by_name.contains_key(&name) || name.eq_ignore_ascii_case("root") {
            return Err(
                ParseError::at_line(name_line, ParseErrorKind::DuplicateBone { name })
                    .with_column(name_column),
            );
        }
        if draft.limits_open.is_some_and(|cursor| cursor.inside) {
            return Err(ParseError::at_line(
                number,
                bad_limits("a `(` pair is not closed"),
            ));
        }
        let mut limits = draft.limits;
        if limits.is_empty() {
            limits = vec![(f64::NEG_INFINITY, f64::INFINITY); draft.dofs.len()];
        } else if limits.len() != draft.dofs.len() {
            return Err(ParseError::at_line(
                draft.limits_line.unwrap_or(number),
                ParseErrorKind::LimitsMismatch {
                    bone: name,
                    dofs: draft.dofs.len(),
                    limits: limits.len(),
                },
            ));
        }
        self.bone_by_name.insert(name.clone(), self.bones.len());
        self.bones.push(Bone {
            id: draft.id,
            name,
            direction,
            length,
            axis,
            axis_order,
            dofs: draft.dofs,
            limits,
            bodymass: draft.bodymass,
            cofmass: draft.cofmass,
            parent: None,
        });
        Ok(())
    }

    fn hierarchy_line(
        &mut self,
        toks: &[(usize, &str)],
        number: usize,
    ) -> Result<(), (ParseErrorKind, usize)> {
        let (column, first) = toks[0];
        if self.hierarchy_closed {
            return Err((
                ParseErrorKind::Unexpected {
                    expected: "a `:` section after the hierarchy's `end`".into(),
                    found: truncate_for_message(first),
                },
                column,
            ));
        }
        if !self.hierarchy_open {
            if first.eq_ignore_ascii_case("begin") && toks.len() == 1 {
                self.hierarchy_open = true;
                return Ok(());
            }
            return Err((
                ParseErrorKind::Unexpected {
                    expected: "`begin`".into(),
                    found: truncate_for_message(first),
                },
                column,
            ));
        }
        if first.eq_ignore_ascii_case("end") && toks.len() == 1 {
            self.hierarchy_closed = true;
            return Ok(());
        }
        let parent = self.lookup(first, column)?;
        if toks.len() < 2 {
            return Err((
                ParseErrorKind::Unexpected {
                    expected: "a parent followed by its children".into(),
                    found: truncate_for_message(first),
                },
                column,
            ));
        }
        for &(c, child_name) in &toks[1..] {
            let Some(child) = self.lookup(child_name, c)? else {
                return Err((
                    ParseErrorKind::NotATree {
                        reason: "`root` cannot be a child".into(),
                    },
                    c,
                ));
            };
            if self.parent_of.contains_key(&child) {
                return Err((
                    ParseErrorKind::NotATree {
                        reason: format!("bone `{child_name}` has more than one parent"),
                    },
                    c,
                ));
            }
            if parent == Some(child) {
                return Err((
                    ParseErrorKind::NotATree {
                        reason: format!("bone `{child_name}` is its own parent"),
                    },
                    c,
                ));
            }
            self.parent_of.insert(child, (parent, number));
        }
        Ok(())
    }

    /// `None` for `root`, the bone index otherwise.
    fn lookup(&self, name: &str, column: usize) -> Result<Option<usize>, (ParseErrorKind, usize)> {
        if name.eq_ignore_ascii_case("root") {
            return Ok(None);
        }
        self.bone_by_name
            .get(name)
            .copied()
            .map(Some)
            .ok_or_else(|| {
                (
                    ParseErrorKind::UnknownBone {
                        name: truncate_for_message(name),
                    },
                    column,
                )
            })
    }

    fn finish(mut self, last_line: usize) -> Result<Skeleton, ParseError> {
        let at_end = |kind| ParseError::at_line(last_line, kind);
        if let Some(draft) = &self.draft {
            return Err(at_end(ParseErrorKind::Unexpected {
                expected: format!("`end` of the bone block begun on line {}", draft.begin_line),
                found: "end of input".into(),
            }));
        }
        for (section, name) in [
            (Section::Root, ":root"),
            (Section::BoneData, ":bonedata"),
            (Section::Hierarchy, ":hierarchy"),
        ] {
            if !self.seen.contains(&section) {
                return Err(at_end(ParseErrorKind::MissingSection { section: name }));
            }
        }
        if !self.hierarchy_closed {
            return Err(at_end(ParseErrorKind::Unexpected {
                expected: "`end` closing `:hierarchy`".into(),
                found: "end of input".into(),
            }));
        }
        let order = self.root_order.clone().ok_or_else(|| {
            at_end(ParseErrorKind::MissingField {
                block: ":root".into(),
                field: "order",
            })
        })?;
        let axis = self.root_axis.ok_or_else(|| {
            at_end(ParseErrorKind::MissingField {
                block: ":root".into(),
                field: "axis",
            })
        })?;
        for (index, bone) in self.bones.iter_mut().enumerate() {
            match self.parent_of.get(&index) {
                Some(&(parent, _)) => bone.parent = parent,
                None => {
                    return Err(ParseError::at_line(
                        self.hierarchy_line,
                        ParseErrorKind::NotATree {
                            reason: format!("bone `{}` is not connected to the root", bone.name),
                        },
                    ));
                }
            }
        }
        let topological_order = topological_order(&self.bones).map_err(|bone| {
            let line = self
                .parent_of
                .get(&bone)
                .map_or(self.hierarchy_line, |&(_, l)| l);
            ParseError::at_line(
                line,
                ParseErrorKind::NotATree {
                    reason: format!("bone `{}` is part of a cycle", self.bones[bone].name),
                },
            )
        })?;
        Ok(Skeleton {
            version: self.version,
            name: self.name,
            units: self.units,
            documentation: self.documentation,
            root: Root {
                order,
                axis,
                position: self.root_position,
                orientation: self.root_orientation,
            },
            bones: self.bones,
            topological_order,
        })
    }
}

/// Orders bones parents first; `Err(bone)` names a bone on a cycle.
fn topological_order(bones: &[Bone]) -> Result<Vec<usize>, usize> {
    let mut order = Vec::with_capacity(bones.len());
    let mut placed = vec![false; bones.len()];
    // children[0] lists the root's children, children[i + 1] those of bone i.
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); bones.len() + 1];
    for (index, bone) in bones.iter().enumerate() {
        children[bone.parent.map_or(0, |parent| parent + 1)].push(index);
    }
    let mut frontier: Vec<usize> = children[0].iter().rev().copied().collect();
    while let Some(bone) = frontier.pop() {
        placed[bone] = true;
        order.push(bone);
        frontier.extend(children[bone + 1].iter().rev());
    }
    match placed.iter().position(|&done| !done) {
        Some(unreached) => Err(unreached),
        None => Ok(order),
    }
}

fn read_limits(
    toks: &[(usize, &str)],
    cursor: &mut LimitsCursor,
    limits: &mut Vec<(f64, f64)>,
) -> Result<(), (ParseErrorKind, usize)> {
    for &(column, token) in toks {
        let mut rest = token;
        let mut offset = 0;
        while !rest.is_empty() {
            let here = column + offset;
            if let Some(after) = rest.strip_prefix('(') {
                if cursor.inside {
                    return Err((bad_limits("`(` inside a pair"), here));
                }
                cursor.inside = true;
                cursor.count = 0;
                rest = after;
                offset += 1;
                continue;
            }
            if let Some(after) = rest.strip_prefix(')') {
                if !cursor.inside || cursor.count != 2 {
                    return Err((bad_limits("a pair needs `(min max)`"), here));
                }
                cursor.inside = false;
                let [low, high] = cursor.pending;
                if low > high {
                    return Err((bad_limits(&format!("min {low} is above max {high}")), here));
                }
                limits.push((low, high));
                rest = after;
                offset += 1;
                continue;
            }
            let end = rest.find([')', '(']).unwrap_or(rest.len());
            let text = &rest[..end];
            if !cursor.inside || cursor.count == 2 {
                return Err((bad_limits("values must stand inside `(min max)`"), here));
            }
            let value = parse_limit(text).ok_or_else(|| {
                (
                    ParseErrorKind::ExpectedNumber {
                        what: "a limit".into(),
                        found: truncate_for_message(text),
                    },
                    here,
                )
            })?;
            cursor.pending[cursor.count] = value;
            cursor.count += 1;
            rest = &rest[end..];
            offset += end;
        }
    }
    Ok(())
}

/// A limit value: a number, or `inf`/`-inf` for an unbounded side.
fn parse_limit(text: &str) -> Option<f64> {
    let value = text.parse::<f64>().ok()?;
    (!value.is_nan()).then_some(value)
}

fn bad_limits(reason: &str) -> ParseErrorKind {
    ParseErrorKind::BadLimits {
        reason: reason.to_string(),
    }
}

fn unknown_keyword(key: &str) -> ParseErrorKind {
    ParseErrorKind::UnknownKeyword {
        keyword: truncate_for_message(key),
    }
}

fn join_rest(rest: &[(usize, &str)]) -> String {
    rest.iter().map(|(_, t)| *t).collect::<Vec<_>>().join(" ")
}

fn expect_value<'a>(
    toks: &[(usize, &'a str)],
    key: &str,
) -> Result<(usize, &'a str), (ParseErrorKind, usize)> {
    if toks.len() != 2 {
        return Err((
            ParseErrorKind::WrongCount {
                what: format!("`{}`", truncate_for_message(key)),
                expected: 1,
                found: toks.len() - 1,
            },
            toks[0].0,
        ));
    }
    Ok(toks[1])
}

fn parse_value(token: &str, column: usize, what: &str) -> Result<f64, (ParseErrorKind, usize)> {
    parse_number(token, || what.to_string()).map_err(|kind| (kind, column))
}

fn triple(toks: &[(usize, &str)], what: &str) -> Result<[f64; 3], (ParseErrorKind, usize)> {
    if toks.len() != 4 {
        return Err((
            ParseErrorKind::WrongCount {
                what: what.to_string(),
                expected: 3,
                found: toks.len() - 1,
            },
            toks[0].0,
        ));
    }
    let mut out = [0.0; 3];
    for (slot, &(column, token)) in out.iter_mut().zip(&toks[1..]) {
        *slot = parse_value(token, column, what)?;
    }
    Ok(out)
}

fn axis_order(token: &str, column: usize) -> Result<AxisOrder, (ParseErrorKind, usize)> {
    AxisOrder::parse(token).ok_or_else(|| {
        (
            ParseErrorKind::UnknownAxisOrder {
                token: truncate_for_message(token),
            },
            column,
        )
    })
}
