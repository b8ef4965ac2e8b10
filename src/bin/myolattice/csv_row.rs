//! CSV rows formatted without `fmt`: floats through `ryu` (shortest round-trip form, an
//! exponent where it is shorter), integers through `itoa`. `simulate` writes ~10⁵ numbers
//! per simulated second; with `write!`'s float formatting that took about as long as the
//! mechanics itself.

use std::io::Write;

/// One CSV line being built in a reused buffer.
#[derive(Default)]
pub struct Row {
    line: Vec<u8>,
    float: ryu::Buffer,
    int: itoa::Buffer,
}

impl Row {
    /// Appends a float field (`NaN`, `inf` and `-inf` as Rust prints them).
    pub fn f(&mut self, x: f64) -> &mut Self {
        self.sep();
        if x.is_finite() {
            self.line
                .extend_from_slice(self.float.format_finite(x).as_bytes());
        } else {
            self.line.extend_from_slice(x.to_string().as_bytes());
        }
        self
    }

    /// Appends an integer field.
    pub fn u(&mut self, x: u64) -> &mut Self {
        self.sep();
        self.line.extend_from_slice(self.int.format(x).as_bytes());
        self
    }

    /// Appends a text field as it is (the caller keeps it free of commas and quotes).
    pub fn s(&mut self, x: &str) -> &mut Self {
        self.sep();
        self.line.extend_from_slice(x.as_bytes());
        self
    }

    /// Writes the line with its newline and starts the next one.
    pub fn end(&mut self, w: &mut dyn Write) -> std::io::Result<()> {
        self.line.push(b'\n');
        let r = w.write_all(&self.line);
        self.line.clear();
        r
    }

    fn sep(&mut self) {
        if !self.line.is_empty() {
            self.line.push(b',');
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Row;

    #[test]
    fn fields_round_trip_and_are_comma_separated() {
        let mut r = Row::default();
        let mut out = Vec::new();
        let xs = [0.001, -1.5e-300, 123456.789, 0.0, 1.0 / 3.0];
        r.u(7).s("posterior");
        for x in xs {
            r.f(x);
        }
        r.f(f64::NAN).end(&mut out).unwrap();
        r.u(8).end(&mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 2);
        let fields: Vec<&str> = lines[0].split(',').collect();
        assert_eq!(fields[..2], ["7", "posterior"]);
        for (f, x) in fields[2..7].iter().zip(xs) {
            assert_eq!(f.parse::<f64>().unwrap().to_bits(), x.to_bits(), "{f}");
        }
        assert_eq!(fields[7], "NaN");
        assert_eq!(lines[1], "8");
    }
}
