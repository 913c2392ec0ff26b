//! The authors' annotation table: `Filename`, then per colour a column
//! `"<colour> (bb, start, end)"` holding `"[(x1, y1), (x2, y2)], start, end"`
//! or `None`. Their file has an empty row after the header and no final
//! newline; export writes the same, so an import–export round trip gives the
//! file back byte for byte.

use super::doc::{AnnotatedObject, AnnotationDoc, Interval};
use crate::geometry::BoxPx;
use crate::imageio::natural_cmp;

/// The frame size of the authors' crops, which their boxes are in.
pub const AUTHORS_FRAME_SIZE: [u32; 2] = [700, 950];

fn parse_cell(cell: &str) -> Result<Option<(BoxPx, usize, usize)>, String> {
    let cell = cell.trim();
    if cell == "None" || cell.is_empty() {
        return Ok(None);
    }
    let nums: Vec<&str> = cell.split(|c: char| !c.is_ascii_digit() && c != '.' && c != '-').filter(|s| !s.is_empty()).collect();
    let shape_ok = cell.starts_with("[(") && cell.contains(")],") && nums.len() == 6;
    if !shape_ok {
        return Err(format!("{cell:?} is not \"[(x1, y1), (x2, y2)], start, end\" or None"));
    }
    let f = |s: &str| s.parse::<f64>().map_err(|_| format!("{s:?} is not a number"));
    let u = |s: &str| s.parse::<usize>().map_err(|_| format!("{s:?} is not a frame number"));
    Ok(Some((BoxPx::new(f(nums[0])?, f(nums[1])?, f(nums[2])?, f(nums[3])?), u(nums[4])?, u(nums[5])?)))
}

/// The authors' table could not be read or written.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CsvError {
    /// The file (or text) named `path` is not the authors' table.
    #[error("{path}: {reason}")]
    Import { path: String, reason: String },
    #[error("{path}: no row for configuration {configuration:?} (it has {first_rows}, …); set the configuration name first")]
    NoRow { path: String, configuration: String, first_rows: String },
    /// A recording's annotation does not fit the table.
    #[error("{configuration}: {reason}")]
    Export { configuration: String, reason: String },
    #[error("cannot write the table: {0}")]
    Write(String),
}

/// One document per configuration row (the empty rows are skipped).
pub fn import_csv(text: &str, what: &str) -> Result<Vec<AnnotationDoc>, CsvError> {
    let err = |reason: String| CsvError::Import { path: what.into(), reason };
    let mut reader = csv::ReaderBuilder::new().flexible(false).from_reader(text.as_bytes());
    let header = reader.headers().map_err(|e| err(e.to_string()))?.clone();
    if header.get(0) != Some("Filename") || header.len() < 2 {
        return Err(err("the first column must be \"Filename\", then one column per colour".into()));
    }
    let colors: Vec<String> = header.iter().skip(1).map(|h| h.split_whitespace().next().unwrap_or("").to_string()).collect();
    let mut docs = Vec::new();
    for (i, rec) in reader.records().enumerate() {
        let line = i + 2;
        let rec = rec.map_err(|e| err(format!("line {line}: {e}")))?;
        let name = rec.get(0).unwrap_or("").trim();
        if name.is_empty() {
            if rec.iter().all(|c| c.trim().is_empty()) {
                continue;
            }
            return Err(err(format!("line {line}: a row without a Filename")));
        }
        let mut doc = AnnotationDoc::new(name, AUTHORS_FRAME_SIZE);
        doc.source_row = Some(i);
        for (c, color) in colors.iter().enumerate() {
            let cell = rec.get(c + 1).unwrap_or("");
            let parsed = parse_cell(cell).map_err(|e| err(format!("line {line}, column {color:?}: {e}")))?;
            if let Some((bbox, first, last)) = parsed {
                doc.objects.push(AnnotatedObject { color: color.clone(), bbox });
                doc.intervals.push(Interval { object: color.clone(), first, last });
            }
        }
        let known: Vec<&str> = colors.iter().map(String::as_str).collect();
        doc.validate(&known).map_err(|e| err(format!("line {line} ({name}): {e}")))?;
        docs.push(doc);
    }
    Ok(docs)
}

/// The row of the authors' table for `configuration` (matched by name, so
/// a recording never takes another configuration's boxes).
pub fn row_for(text: &str, what: &str, configuration: &str) -> Result<AnnotationDoc, CsvError> {
    let rows = import_csv(text, what)?;
    rows.iter().find(|r| r.configuration == configuration).cloned().ok_or_else(|| {
        let names: Vec<&str> = rows.iter().take(5).map(|r| r.configuration.as_str()).collect();
        CsvError::NoRow { path: what.into(), configuration: configuration.into(), first_rows: names.join(", ") }
    })
}

/// The table for `docs` with one column per colour in `colors`, in the
/// documents' original row order (others after, by name).
pub fn export_csv(docs: &[AnnotationDoc], colors: &[&str]) -> Result<String, CsvError> {
    let mut order: Vec<&AnnotationDoc> = docs.iter().collect();
    order.sort_by(|a, b| match (a.source_row, b.source_row) {
        (Some(x), Some(y)) => x.cmp(&y),
        (Some(_), None) => std::cmp::Ordering::Less,
        (None, Some(_)) => std::cmp::Ordering::Greater,
        (None, None) => natural_cmp(&a.configuration, &b.configuration),
    });
    let mut w = csv::WriterBuilder::new().terminator(csv::Terminator::Any(b'\n')).from_writer(Vec::new());
    let mut header = vec!["Filename".to_string()];
    header.extend(colors.iter().map(|c| format!("{c} (bb, start, end)")));
    let csv_err = |e: csv::Error| CsvError::Write(e.to_string());
    w.write_record(&header).map_err(csv_err)?;
    w.write_record(vec![""; header.len()]).map_err(csv_err)?;
    for d in order {
        let mut row = vec![d.configuration.clone()];
        for color in colors {
            row.push(cell_for(d, color)?);
        }
        if let Some(o) = d.objects.iter().find(|o| !colors.contains(&o.color.as_str())) {
            return Err(CsvError::Export {
                configuration: d.configuration.clone(),
                reason: format!("colour {:?} has no column in the table", o.color),
            });
        }
        w.write_record(&row).map_err(csv_err)?;
    }
    let bytes = w.into_inner().map_err(|e| CsvError::Write(e.to_string()))?;
    let text = String::from_utf8(bytes).map_err(|e| CsvError::Write(e.to_string()))?;
    Ok(text.trim_end_matches('\n').to_string())
}

fn cell_for(d: &AnnotationDoc, color: &str) -> Result<String, CsvError> {
    let export = |reason: String| CsvError::Export { configuration: d.configuration.clone(), reason };
    let object = d.objects.iter().find(|o| o.color == color);
    let intervals: Vec<&Interval> = d.intervals.iter().filter(|i| i.object == color).collect();
    match (object, intervals.as_slice()) {
        (None, []) => Ok("None".into()),
        (Some(o), [iv]) => {
            let b = o.bbox;
            Ok(format!("[({}, {}), ({}, {})], {}, {}", b.x1, b.y1, b.x2, b.y2, iv.first, iv.last))
        }
        (Some(_), []) => Err(export(format!("the {color} object has no pointing interval; the table holds a box only with one"))),
        (_, many) => Err(export(format!("{} intervals for {color}; the table holds one per colour", many.len()))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TABLE: &str = "Filename,\"red (bb, start, end)\",\"yellow (bb, start, end)\",\"green (bb, start, end)\"\n,,,\n\
        o1_r1_li1,None,None,\"[(96, 504), (182, 604)], 62, 100\"\n\
        amb1_o2_r1_m,\"[(192, 504), (279, 611)], 135, 169\",\"[(403, 510), (488, 611)], 73, 95\",None";

    #[test]
    fn round_trip_is_byte_exact() {
        let docs = import_csv(TABLE, "t.csv").unwrap();
        assert_eq!(docs.len(), 2);
        assert_eq!(docs[1].ambiguity_class, super::super::AmbiguityClass::A1);
        assert_eq!(docs[1].intervals[1], Interval { object: "yellow".into(), first: 73, last: 95 });
        assert_eq!(export_csv(&docs, &["red", "yellow", "green"]).unwrap(), TABLE);
    }

    #[test]
    fn malformed_rows_are_named() {
        let bad = TABLE.replace("[(96, 504), (182, 604)], 62, 100", "[(96, 504)], 62");
        let e = import_csv(&bad, "t.csv").unwrap_err();
        assert!(matches!(&e, CsvError::Import { path, reason } if path == "t.csv" && reason.contains("line 3, column \"green\"")), "{e}");
        let outside = TABLE.replace("(182, 604)", "(982, 604)");
        assert!(import_csv(&outside, "t.csv").unwrap_err().to_string().contains("line 3 (o1_r1_li1)"));
        let backwards = TABLE.replace("62, 100", "100, 62");
        assert!(import_csv(&backwards, "t.csv").unwrap_err().to_string().contains("after the last"));
        assert!(import_csv("Name,red\n", "t.csv").unwrap_err().to_string().contains("Filename"));
    }
}
