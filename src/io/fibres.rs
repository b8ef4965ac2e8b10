//! Reading digitized fibre CSV files (`layer,fibre,point,x,y,z[,region]`).

use std::path::Path;

use crate::architecture::{FibreSet, FibreSetError, LengthUnit};

impl FibreSet {
    /// Reads a fibre CSV file; one [`FibreSet`] per region, in order of first appearance.
    ///
    /// # Failures
    /// [`FibreSetError::Io`] naming the file, or what [`FibreSet::parse_csv`] reports
    /// (file, row, column).
    ///
    /// # Examples
    /// ```
    /// use myolattice::architecture::{FibreSet, LengthUnit};
    /// let dir = tempfile::tempdir().unwrap();
    /// let path = dir.path().join("f.csv");
    /// std::fs::write(&path, "layer,fibre,point,x,y,z\n\
    ///     0,0,0,0,0,0\n0,0,1,10,0,0\n0,1,0,0,5,0\n0,1,1,10,5,0\n\
    ///     1,0,0,0,0,5\n1,0,1,10,0,5\n1,1,0,0,5,5\n1,1,1,10,5,5\n").unwrap();
    /// let sets = FibreSet::read_csv(&path, LengthUnit::Millimetre).unwrap();
    /// assert_eq!(sets[0].layers.len(), 2);
    /// let e = FibreSet::read_csv(dir.path().join("none.csv"), LengthUnit::Metre).unwrap_err();
    /// assert!(e.to_string().contains("none.csv"), "{e}");
    /// ```
    pub fn read_csv(path: impl AsRef<Path>, unit: LengthUnit) -> Result<Vec<Self>, FibreSetError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| FibreSetError::Io {
            file: file.clone(),
            source,
        })?;
        Self::parse_csv(&text, &file, unit)
    }
}
