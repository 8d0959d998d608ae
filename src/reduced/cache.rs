//! The reduced model's modes on disk: built once, reused by later runs of the same model.
//!
//! A cache file holds the kept modes (eigenvalues and shapes over the free dofs) with the
//! key it was built for: a 64-bit FNV-1a hash of the discretised model (its free dofs and
//! the values and pattern of K and M), the tool's version and the cutoff. A file whose key
//! differs (another model, another version of groan, another cutoff) is never used: the
//! modes are built again and the file replaced. Files are written atomically (a
//! temporary file in the same folder, then renamed), so a run stopped mid-write leaves
//! the old file or none. The factor of K - s M is not stored: a run factors it again
//! (seconds), for the residual flexibility.

use crate::discrete::Discretised;
use crate::fem::assembly::Sparse;
use std::path::{Path, PathBuf};

/// The file format's version; files of another are rebuilt.
const FORMAT: u32 = 1;
const MAGIC: &[u8; 8] = b"GROANRED";

/// What a cache file is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CacheKey {
    /// Hash of the discretised model's free dofs, K and M.
    pub model: u64,
    /// Hash of the tool's version.
    pub version: u64,
    /// The cutoff's bits, Hz.
    pub cutoff_bits: u64,
}

/// 64-bit FNV-1a over bytes.
struct Fnv(u64);

impl Fnv {
    fn new() -> Fnv {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 ^= u64::from(x);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    fn u64(&mut self, v: u64) {
        self.bytes(&v.to_le_bytes());
    }
}

fn hash_sparse(h: &mut Fnv, a: &Sparse) {
    let sym = a.symbolic();
    h.u64(a.nrows() as u64);
    for &c in sym.col_ptr() {
        h.u64(c as u64);
    }
    for &r in sym.row_idx() {
        h.u64(r as u64);
    }
    for &v in a.val() {
        h.u64(v.to_bits());
    }
}

impl CacheKey {
    /// The key of `disc`'s reduction at `cutoff_hz`.
    pub fn of(disc: &Discretised, cutoff_hz: f64) -> CacheKey {
        let mut h = Fnv::new();
        for &d in &disc.free {
            h.u64(d as u64);
        }
        hash_sparse(&mut h, &disc.k);
        hash_sparse(&mut h, &disc.m);
        let mut v = Fnv::new();
        v.bytes(env!("CARGO_PKG_VERSION").as_bytes());
        CacheKey { model: h.0, version: v.0, cutoff_bits: cutoff_hz.to_bits() }
    }
}

/// The modes a cache file holds.
pub struct CachedModes {
    pub eigenvalues: Vec<f64>,
    pub shapes: Vec<Vec<f64>>,
}

/// What reading a cache file found.
pub enum Lookup {
    /// The file holds this key's modes.
    Hit(CachedModes),
    /// No file.
    Missing,
    /// A file for another model, version or cutoff, or unreadable: why.
    Stale(String),
}

/// The default cache folder: the user's cache folder's `groan/` (XDG_CACHE_HOME or
/// ~/.cache on Linux); none when the platform has none.
pub fn default_folder() -> Option<PathBuf> {
    dirs::cache_dir().map(|d| d.join("groan"))
}

/// How many models of one case name, mesh level, cutoff and mass (the variants of a
/// parameter study) a cache folder keeps; the least recently written go first.
pub const KEPT_VARIANTS: usize = 4;

/// The cache file of the reduction of `disc` (case `case_name`) in `folder`, named by the
/// case, its free dof count (a mesh level of its own), the cutoff, the mass (when not the
/// consistent one) and the model's hash (eight hex digits), so that variants of a case
/// are kept apart instead of replacing each other.
pub fn file_in(folder: &Path, case_name: &str, disc: &Discretised, settings: &super::ReductionSettings) -> PathBuf {
    let model = CacheKey::of(disc, settings.cutoff_hz).model;
    folder.join(variant_name(case_name, disc.free.len(), settings, model))
}

fn variant_name(case_name: &str, free_dofs: usize, settings: &super::ReductionSettings, model: u64) -> String {
    let safe: String =
        case_name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '_' || c == '-' { c } else { '_' }).collect();
    let mass = match settings.mass {
        super::ReductionMass::Consistent => String::new(),
        other => format!("-{}", other.name()),
    };
    format!("{safe}-{free_dofs}-{}Hz{mass}-{:08x}.reduced", settings.cutoff_hz, model as u32)
}

/// The part of a variant's file name before its model hash (`name-` of `name-1a2b3c4d.reduced`),
/// if it has one.
fn variant_prefix(file_name: &str) -> Option<&str> {
    let stem = file_name.strip_suffix(".reduced")?;
    let (prefix, hash) = stem.rsplit_once('-')?;
    (hash.len() == 8 && hash.bytes().all(|b| b.is_ascii_hexdigit())).then(|| &file_name[..prefix.len() + 1])
}

/// Removes the other variants of `file` beyond the `keep` most recently written (with it),
/// files named as [`file_in`] names them; returns those removed. A file named otherwise
/// leaves the folder alone.
pub fn prune_variants(file: &Path, keep: usize) -> Vec<PathBuf> {
    let (Some(dir), Some(name)) = (file.parent(), file.file_name().and_then(|n| n.to_str())) else {
        return Vec::new();
    };
    let Some(prefix) = variant_prefix(name) else { return Vec::new() };
    let Ok(entries) = std::fs::read_dir(dir) else { return Vec::new() };
    let mut others: Vec<(std::time::SystemTime, PathBuf)> = entries
        .flatten()
        .filter_map(|e| {
            let n = e.file_name().into_string().ok()?;
            if n == name || variant_prefix(&n) != Some(prefix) {
                return None;
            }
            Some((e.metadata().ok()?.modified().ok()?, e.path()))
        })
        .collect();
    others.sort_by_key(|o| std::cmp::Reverse(o.0));
    let mut removed = Vec::new();
    for (_, path) in others.into_iter().skip(keep.saturating_sub(1)) {
        if std::fs::remove_file(&path).is_ok() {
            removed.push(path);
        }
    }
    removed
}

/// What a run says about its cache.
pub fn describe(used: &super::CacheUse) -> String {
    use super::CacheUse;
    match used {
        CacheUse::None => "not cached".into(),
        CacheUse::Read(p) => format!("read from the cache {}", p.display()),
        CacheUse::Written { path, replaced: None } => format!("built and cached in {}", path.display()),
        CacheUse::Written { path, replaced: Some(why) } => {
            format!("built again: the cache {} was not used ({why}); replaced", path.display())
        }
        CacheUse::NotWritten { path, replaced, why } => format!(
            "built{}; the cache {} could not be written ({why})",
            replaced.as_ref().map(|r| format!(" again (the cache was not used: {r})")).unwrap_or_default(),
            path.display()
        ),
    }
}

fn take<'a>(b: &mut &'a [u8], n: usize) -> Option<&'a [u8]> {
    if b.len() < n {
        return None;
    }
    let (head, tail) = b.split_at(n);
    *b = tail;
    Some(head)
}

fn take_u64(b: &mut &[u8]) -> Option<u64> {
    take(b, 8).map(|x| u64::from_le_bytes(x.try_into().expect("8 bytes")))
}

/// Reads `path` for `key` with `free` free dofs.
pub fn read(path: &Path, key: &CacheKey, free: usize) -> Lookup {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Lookup::Missing,
        Err(e) => return Lookup::Stale(format!("it could not be read ({e})")),
    };
    let mut b = bytes.as_slice();
    if take(&mut b, 8) != Some(MAGIC.as_slice()) {
        return Lookup::Stale("it is not a groan reduction file".into());
    }
    let format = take(&mut b, 4).map(|x| u32::from_le_bytes(x.try_into().expect("4 bytes")));
    if format != Some(FORMAT) {
        return Lookup::Stale(format!("it has file format {format:?}, this groan reads {FORMAT}"));
    }
    let (model, version, cutoff) = (take_u64(&mut b), take_u64(&mut b), take_u64(&mut b));
    if version != Some(key.version) {
        return Lookup::Stale(format!(
            "it was built by another version of groan (this is {})",
            env!("CARGO_PKG_VERSION")
        ));
    }
    if model != Some(key.model) {
        return Lookup::Stale(
            "it belongs to another model (the mesh, a material, a connection or a boundary differs)".into(),
        );
    }
    if cutoff != Some(key.cutoff_bits) {
        return Lookup::Stale("it was built for another cutoff".into());
    }
    let (Some(n), Some(m)) = (take_u64(&mut b), take_u64(&mut b)) else {
        return Lookup::Stale("it is cut short".into());
    };
    if n as usize != free {
        return Lookup::Stale(format!("it has {n} free dofs, the model {free}"));
    }
    let need = (m as usize).saturating_mul(n as usize + 1).saturating_mul(8);
    if b.len() != need {
        return Lookup::Stale(format!("it holds {} bytes of modes, {need} expected", b.len()));
    }
    let mut vals = b.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")));
    let eigenvalues: Vec<f64> = vals.by_ref().take(m as usize).collect();
    let shapes: Vec<Vec<f64>> = (0..m).map(|_| vals.by_ref().take(n as usize).collect()).collect();
    Lookup::Hit(CachedModes { eigenvalues, shapes })
}

/// Writes the modes to `path` atomically (the folder made if need be).
pub fn write(path: &Path, key: &CacheKey, eigenvalues: &[f64], shapes: &[Vec<f64>]) -> std::io::Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let n = shapes.first().map_or(0, Vec::len);
    let mut out = Vec::with_capacity(64 + 8 * eigenvalues.len() * (n + 1));
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT.to_le_bytes());
    for v in [key.model, key.version, key.cutoff_bits, n as u64, eigenvalues.len() as u64] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for v in eigenvalues.iter().chain(shapes.iter().flatten()) {
        out.extend_from_slice(&v.to_le_bytes());
    }
    let tmp = path.with_extension(format!("tmp{}", std::process::id()));
    std::fs::write(&tmp, &out)?;
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_variant_is_named_by_its_model_and_the_oldest_beyond_the_kept_go() {
        let s = super::super::ReductionSettings { cutoff_hz: 3000.0, ..Default::default() };
        assert_eq!(variant_name("rig 1", 10, &s, 0xdead_beef_0123_4567), "rig_1-10-3000Hz-01234567.reduced");
        assert_eq!(variant_prefix("rig-10-3000Hz-01234567.reduced"), Some("rig-10-3000Hz-"));
        assert_eq!(variant_prefix("rig.reduced"), None);
        assert_eq!(variant_prefix("rig-10-3000Hz.reduced"), None);
        let dir = tempfile::tempdir().unwrap();
        let t0 = std::time::SystemTime::now();
        let mut files = Vec::new();
        for k in 0..6u64 {
            let f = dir.path().join(variant_name("rig", 10, &s, k));
            std::fs::write(&f, b"x").unwrap();
            let at = t0 - std::time::Duration::from_secs(100 - k);
            std::fs::File::options().write(true).open(&f).unwrap().set_modified(at).unwrap();
            files.push(f);
        }
        // another case's and another cutoff's files stay
        let other = dir.path().join(variant_name("other", 10, &s, 1));
        let cutoff = super::super::ReductionSettings { cutoff_hz: 5000.0, ..s };
        let other_cutoff = dir.path().join(variant_name("rig", 10, &cutoff, 1));
        std::fs::write(&other, b"x").unwrap();
        std::fs::write(&other_cutoff, b"x").unwrap();
        // the oldest (k = 0) is the one just written: it stays, with the three newest
        let mut removed = prune_variants(&files[0], 4);
        removed.sort();
        assert_eq!(removed, vec![files[1].clone(), files[2].clone()]);
        for f in [&files[0], &files[3], &files[4], &files[5], &other, &other_cutoff] {
            assert!(f.exists(), "{}", f.display());
        }
        assert!(prune_variants(&dir.path().join("rig.reduced"), 1).is_empty());
    }
}
