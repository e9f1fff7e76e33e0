//! The value of a shapefile attribute (a `.dbf` field), shared by the reader (`shp.rs`) and
//! the writer (`shp_write.rs`).

/// An attribute value from the `.dbf` table.
#[derive(Clone, Debug, PartialEq)]
pub enum AttrValue {
    /// a numeric field
    Number(f64),
    /// a text, date or logical field, as text
    Text(String),
    /// an empty field
    Null,
}

impl AttrValue {
    /// The value as a number: `Number`, or `Text` that parses as one
    /// (surrounding blanks ignored, a decimal comma accepted). Empty text,
    /// `Null` and NaN give `None`.
    pub fn as_number(&self) -> Option<f64> {
        match self {
            AttrValue::Number(v) if !v.is_nan() => Some(*v),
            AttrValue::Text(s) => {
                let t = s.trim();
                t.parse::<f64>()
                    .or_else(|_| t.replace(',', ".").parse::<f64>())
                    .ok()
                    .filter(|v| !v.is_nan())
            }
            _ => None,
        }
    }
    /// The value as text (numbers formatted); `None` for `Null`/empty text.
    pub fn as_text(&self) -> Option<String> {
        match self {
            AttrValue::Number(v) if !v.is_nan() => Some(format!("{v}")),
            AttrValue::Text(s) if !s.trim().is_empty() => Some(s.trim().to_string()),
            _ => None,
        }
    }
}
