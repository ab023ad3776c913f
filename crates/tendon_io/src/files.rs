//! Writes that cannot destroy: a file is written to a temporary file in the target's
//! folder, flushed to disk, then renamed over the target, so an interrupted write (an
//! error half way, a full disk, a killed process) leaves the old file as it was and no
//! partial file under the target's name. The temporary file is named
//! `.NAME.partial-PID.EXT` (the extension kept, for writers that go by it) and removed
//! when the write does not complete.

use std::fs::File;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// A file being written in place of `target`: [`commit`](Self::commit) puts it there;
/// dropped uncommitted, it is removed and `target` is left as it was.
#[derive(Debug)]
pub struct AtomicFile {
    temp: PathBuf,
    target: PathBuf,
    file: Option<File>,
}

/// The temporary name for `target`, beside it.
pub fn temporary_for(target: &Path) -> PathBuf {
    let dir = match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_owned(),
        _ => PathBuf::from("."),
    };
    let stem = target
        .file_stem()
        .map_or_else(|| "out".into(), |s| s.to_string_lossy().into_owned());
    let ext = target
        .extension()
        .map_or_else(String::new, |e| format!(".{}", e.to_string_lossy()));
    dir.join(format!(".{stem}.partial-{}{ext}", std::process::id()))
}

impl AtomicFile {
    /// Starts writing in place of `target`.
    pub fn create(target: &Path) -> io::Result<Self> {
        let temp = temporary_for(target);
        let file = File::create(&temp)?;
        Ok(Self {
            temp,
            target: target.to_owned(),
            file: Some(file),
        })
    }

    /// Where the bytes go until the commit (for a program told to write to a path).
    pub fn temporary_path(&self) -> &Path {
        &self.temp
    }

    /// Flushes the bytes to disk and renames the file over the target.
    pub fn commit(mut self) -> io::Result<()> {
        if let Some(f) = self.file.take() {
            f.sync_all()?;
        }
        std::fs::rename(&self.temp, &self.target)
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        match &mut self.file {
            Some(f) => f.write(buf),
            None => Err(io::Error::other("the file was committed")),
        }
    }

    fn flush(&mut self) -> io::Result<()> {
        self.file.as_mut().map_or(Ok(()), Write::flush)
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        // Committed files were renamed away; this removes only an unfinished one.
        let _ = std::fs::remove_file(&self.temp);
    }
}

/// Whether `a` and `b` name the same existing file (links and `..` followed).
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// Writes `bytes` in place of `path` through an [`AtomicFile`].
pub fn write_atomically(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes)?;
    f.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn listing(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_write_lands_whole_or_leaves_the_old_file() {
        let dir = std::env::temp_dir().join(format!("tendon-files-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("sub")).unwrap();
        let f = dir.join("scene.glb");
        std::fs::write(&f, b"the old scene").unwrap();
        // A writer that fails half way (the caller's error path drops the file).
        {
            let mut a = AtomicFile::create(&f).unwrap();
            a.write_all(b"half of a new").unwrap();
            assert!(a.temporary_path().exists());
            assert_eq!(
                a.temporary_path().extension().and_then(|e| e.to_str()),
                Some("glb")
            );
        }
        assert_eq!(std::fs::read(&f).unwrap(), b"the old scene");
        assert_eq!(listing(&dir), ["scene.glb", "sub"]);
        // A write that lands.
        write_atomically(&f, b"the new scene").unwrap();
        assert_eq!(std::fs::read(&f).unwrap(), b"the new scene");
        // Over a folder, or into one that is not there: an error, nothing left behind.
        assert!(write_atomically(&dir.join("sub"), b"x").is_err());
        assert!(write_atomically(&dir.join("missing/x.glb"), b"x").is_err());
        assert_eq!(listing(&dir), ["scene.glb", "sub"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
