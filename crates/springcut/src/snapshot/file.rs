//! The snapshot file: a 24-byte header (magic, format version, body length, CRC-32 of the
//! body), then the body, the [`SnapshotRecord`] in postcard's encoding (f32 as its four
//! little-endian bytes, so every bit survives). Written to a temporary file beside the target,
//! flushed and renamed over it, so a crash never leaves half a file under the target's name.
//! The byte-by-byte layout is in `docs/snapshots.md`.

use std::io::Write;
use std::path::Path;

use super::Snapshot;
use super::record::{PointRecord, SlitRecord, SnapshotRecord, SurfaceRecord};
use crate::error::{Error, SnapshotFault};

/// The first eight bytes of every snapshot file. The high first byte catches a transfer that
/// strips the eighth bit, the newline one that rewrites line ends (as PNG's signature does).
pub(crate) const MAGIC: [u8; 8] = *b"\x89SPRCUT\n";
/// The format version this build writes: 6 since where each slit decided its base's vertices
/// follows the slits' new points (which since 5 follow the slits in progress, which since 4
/// follow the surfaces, which since 3 follow the record). Version 5 still reads, its blades
/// deciding the slit's vertices where they are at the next step; version 4 too, its blades'
/// next steps binding the slit's vertices afresh; version 3 with no
/// slit in progress; version 2
/// (physical materials, no surfaces) too, its surfaces made anew from the scene; version 1
/// (spring constants and masses only) does not.
pub(crate) const FORMAT_VERSION: u32 = 6;
/// The oldest format version this build reads.
const OLDEST_READ: u32 = 2;
/// Magic, version (u32), body length (u64), CRC-32 of the body (u32); all little-endian.
pub(crate) const HEADER_LEN: usize = 24;

/// Per body, where its slit in progress decided each of its base's vertices (format 6).
type DecidedRecord = Vec<Option<Vec<Option<[f32; 3]>>>>;

/// The bytes of a snapshot file.
pub(super) fn encode(snapshot: &Snapshot) -> Result<Vec<u8>, Error> {
    let surfaces: Vec<SurfaceRecord> = snapshot.surfaces.iter().map(SurfaceRecord::of).collect();
    let unwritable = |e: postcard::Error| {
        Error::snapshot("<bytes>", SnapshotFault::Unwritable, format!("the state could not be encoded ({e})"))
    };
    let mut body = postcard::to_stdvec(&SnapshotRecord::of(snapshot)).map_err(unwritable)?;
    body.extend(postcard::to_stdvec(&surfaces).map_err(unwritable)?);
    let slits: Vec<Option<SlitRecord>> = snapshot.slits.iter().map(|s| s.as_ref().map(SlitRecord::of)).collect();
    body.extend(postcard::to_stdvec(&slits).map_err(unwritable)?);
    let points: Vec<Option<Vec<PointRecord>>> = (snapshot.slits.iter())
        .map(|s| s.as_ref().and_then(|s| s.points.as_ref()).map(|p| p.iter().map(PointRecord::of).collect()))
        .collect();
    body.extend(postcard::to_stdvec(&points).map_err(unwritable)?);
    let decided: DecidedRecord = (snapshot.slits.iter())
        .map(|s| {
            s.as_ref().and_then(|s| s.decided.as_ref()).map(|d| d.iter().map(|p| p.map(|p| p.to_array())).collect())
        })
        .collect();
    body.extend(postcard::to_stdvec(&decided).map_err(unwritable)?);
    let mut out = Vec::with_capacity(HEADER_LEN + body.len());
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(body.len() as u64).to_le_bytes());
    out.extend_from_slice(&crc32fast::hash(&body).to_le_bytes());
    out.extend_from_slice(&body);
    Ok(out)
}

/// The snapshot in `bytes`; errors name `origin` (a path, or `<bytes>`).
pub(super) fn decode(bytes: &[u8], origin: &str) -> Result<Snapshot, Error> {
    let fail = |fault, message: String| Error::snapshot(origin, fault, message);
    if bytes.is_empty() {
        return Err(fail(
            SnapshotFault::Empty,
            "the file is empty (0 bytes): a save was interrupted before writing, or the wrong file was named; \
             use another snapshot"
                .into(),
        ));
    }
    let magic_len = bytes.len().min(MAGIC.len());
    if bytes[..magic_len] != MAGIC[..magic_len] {
        return Err(fail(
            SnapshotFault::Foreign,
            format!(
                "{}, not a springcut snapshot (which starts with the bytes 89 53 50 52 43 55 54 0A); name a \
                 snapshot file, one written by a snapshot save",
                describe(bytes)
            ),
        ));
    }
    if bytes.len() < HEADER_LEN {
        return Err(fail(
            SnapshotFault::Truncated,
            format!(
                "the file ends after {} bytes, inside the {HEADER_LEN}-byte header: it was cut short; use another snapshot",
                bytes.len()
            ),
        ));
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    let length = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
    let checksum = u32::from_le_bytes(bytes[20..24].try_into().expect("4 bytes"));
    if !(OLDEST_READ..=FORMAT_VERSION).contains(&version) {
        let why = if version > FORMAT_VERSION {
            "a newer springcut wrote it; open it with that version"
        } else {
            "an older springcut wrote it, in a format this build no longer reads"
        };
        return Err(fail(
            SnapshotFault::Version,
            format!(
                "format version {version}, but this build (springcut {}) reads versions {OLDEST_READ} to {FORMAT_VERSION}: {why}",
                env!("CARGO_PKG_VERSION")
            ),
        ));
    }
    let body = &bytes[HEADER_LEN..];
    if (body.len() as u64) < length {
        return Err(fail(
            SnapshotFault::Truncated,
            format!(
                "the body holds {} of the {length} bytes its header announces: the file was cut short \
                 (an interrupted copy?); use another snapshot",
                body.len()
            ),
        ));
    }
    if body.len() as u64 > length {
        return Err(fail(
            SnapshotFault::Corrupted,
            format!(
                "{} bytes follow the {length}-byte body its header announces: the file was appended to or \
                 damaged; use another snapshot",
                body.len() as u64 - length
            ),
        ));
    }
    let actual = crc32fast::hash(body);
    if actual != checksum {
        return Err(fail(
            SnapshotFault::Corrupted,
            format!(
                "the body's CRC-32 is {actual:08x}, but the header says {checksum:08x}: its bytes changed after \
                 it was written (disk or transfer damage, or an edit); use another snapshot"
            ),
        ));
    }
    let (record, rest): (SnapshotRecord, _) = postcard::take_from_bytes(body).map_err(|e| {
        fail(
            SnapshotFault::Inconsistent,
            format!("the body does not decode ({e}) although its checksum matches; use another snapshot"),
        )
    })?;
    let (surfaces, rest): (Vec<SurfaceRecord>, _) = part(rest, (version, 3), "surfaces", &fail)?;
    let (slits, rest): (Vec<Option<SlitRecord>>, _) = part(rest, (version, 4), "slits in progress", &fail)?;
    let (mut points, rest): (Vec<Option<Vec<PointRecord>>>, _) = part(rest, (version, 5), "slits' new points", &fail)?;
    let (mut decided, rest): (DecidedRecord, _) = part(rest, (version, 6), "slits' decided vertices", &fail)?;
    if !rest.is_empty() {
        return Err(fail(
            SnapshotFault::Inconsistent,
            format!("{} bytes of the body are left after decoding; use another snapshot", rest.len()),
        ));
    }
    let surfaces = surfaces.into_iter().map(SurfaceRecord::into_surface).collect();
    points.resize_with(slits.len(), || None);
    decided.resize_with(slits.len(), || None);
    let slits = (slits.into_iter().zip(points).zip(decided))
        .map(|((s, p), d)| {
            s.map(|s| s.into_slit(p, d.map(|d| d.into_iter().map(|p| p.map(glam::Vec3::from_array)).collect())))
        })
        .collect();
    record.into_snapshot(surfaces, slits, origin)
}

/// A part a later version appended after the record (`since` that version, so empty in a file
/// of an older `version`) and the bytes after it; `what` names it in the error.
fn part<'a, T: serde::de::DeserializeOwned>(
    rest: &'a [u8],
    (version, since): (u32, u32),
    what: &str,
    fail: &impl Fn(SnapshotFault, String) -> Error,
) -> Result<(Vec<T>, &'a [u8]), Error> {
    if version < since {
        return Ok((Vec::new(), rest));
    }
    postcard::take_from_bytes(rest).map_err(|e| {
        let why = format!("its {what} do not decode ({e}) although its checksum matches; use another snapshot");
        fail(SnapshotFault::Inconsistent, why)
    })
}

/// A few words on what a file that is not a snapshot seems to be.
fn describe(bytes: &[u8]) -> String {
    if bytes.starts_with(b"\x89PNG") {
        "the file is a PNG image".into()
    } else if std::str::from_utf8(&bytes[..bytes.len().min(256)]).is_ok_and(|t| !t.contains('\0')) {
        "the file is text (a scene file?)".into()
    } else {
        let head: Vec<String> = bytes.iter().take(8).map(|b| format!("{b:02X}")).collect();
        format!("the file starts with the bytes {}", head.join(" "))
    }
}

/// Whether a snapshot could be written to `path`: its directory exists and may be written, and
/// `path` is not a directory. Callers check this before long work, so that the work is not lost
/// at the end.
pub(crate) fn check_destination(path: &Path) -> Result<(), Error> {
    use std::io::ErrorKind;
    let shown = path.display().to_string();
    let fail = |message: String| Error::snapshot(&shown, SnapshotFault::Unwritable, message);
    let dir = crate::error::directory_of(path);
    match crate::error::unwritable(path, true) {
        None => Ok(()),
        Some(e) if e.kind() == ErrorKind::IsADirectory => {
            Err(fail("is a directory; name a file to write the snapshot to".into()))
        }
        Some(e) if e.kind() == ErrorKind::NotADirectory => {
            let file = crate::error::file_in_the_way(dir).unwrap_or(dir);
            Err(fail(format!(
                "cannot be written: `{}` is a file, not a directory; name a path through directories, or move \
                 the file",
                file.display()
            )))
        }
        Some(e) if e.kind() == ErrorKind::NotFound => Err(fail(format!(
            "cannot be written: the directory `{}` does not exist; create it or save elsewhere",
            dir.display()
        ))),
        Some(e) => Err(fail(format!(
            "cannot be written: a file cannot be made in the directory `{}` ({e}); change its permissions or \
             save elsewhere",
            dir.display()
        ))),
    }
}

/// Writes atomically: a temporary file beside `path`, flushed to disk, renamed over `path`.
pub(super) fn write(snapshot: &Snapshot, path: &Path) -> Result<(), Error> {
    check_destination(path)?;
    let bytes = encode(snapshot)?;
    let shown = path.display().to_string();
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "snapshot".into());
    let temp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    let io = |what: &str, e: std::io::Error| Error::Snapshot {
        path: shown.clone(),
        fault: SnapshotFault::Unwritable,
        message: format!("{what} failed; check the permissions and the free space of its directory"),
        source: Some(Box::new(e)),
    };
    let result = (|| {
        let mut file = std::fs::File::create(&temp).map_err(|e| io("creating the temporary file", e))?;
        file.write_all(&bytes).map_err(|e| io("writing", e))?;
        file.sync_all().map_err(|e| io("flushing to disk", e))?;
        std::fs::rename(&temp, path).map_err(|e| io("renaming the temporary file into place", e))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&temp);
    }
    result
}

/// Reads and decodes a snapshot file.
pub(super) fn read(path: &Path) -> Result<Snapshot, Error> {
    let shown = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| {
        let fix = match e.kind() {
            std::io::ErrorKind::NotFound => "no such file; check the path",
            std::io::ErrorKind::IsADirectory => "is a directory; name a snapshot file",
            std::io::ErrorKind::PermissionDenied => "is not readable; check its permissions",
            _ => "cannot be read",
        };
        Error::Snapshot {
            path: shown.clone(),
            fault: SnapshotFault::Unreadable,
            message: fix.into(),
            source: Some(Box::new(e)),
        }
    })?;
    decode(&bytes, &shown)
}
