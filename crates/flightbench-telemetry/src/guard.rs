//! The output under every MCAP writer of the crate: a [`Guarded`] writer never fails, it keeps
//! the first I/O error in an [`IoFault`] that its owner polls. The container writes through it
//! (it never seeks); `recover`'s writer, the `mcap` crate's, also seeks, and gets answers from
//! the position count after an error (that writer would panic on the next call or on drop).

use std::io::{Seek, SeekFrom, Write};
use std::sync::{Arc, OnceLock};

/// The first I/O error of a [`Guarded`] output, shared with whoever watches it.
#[derive(Debug, Clone, Default)]
pub(crate) struct IoFault(Arc<OnceLock<(std::io::ErrorKind, Option<i32>, String)>>);

impl IoFault {
    /// Whether an error has occurred.
    pub(crate) fn failed(&self) -> bool {
        self.0.get().is_some()
    }

    /// The first error, as a fresh `io::Error` (an OS error keeps its code and text).
    pub(crate) fn error(&self) -> Option<std::io::Error> {
        self.0.get().map(|(kind, raw, text)| match raw {
            Some(code) => std::io::Error::from_raw_os_error(*code),
            None => std::io::Error::new(*kind, text.clone()),
        })
    }

    pub(crate) fn record(&self, e: &std::io::Error) {
        let _ = self.0.set((e.kind(), e.raw_os_error(), e.to_string()));
    }
}

/// A writer that never fails: the first error of `inner` is recorded in [`IoFault`], every
/// later byte is swallowed and seeks are answered from the position count, so a writer above
/// it (the `mcap` crate's, which panics after an inner error) carries on consistently to its
/// end. Whoever owns the output checks [`Guarded::fault`] and reports the error.
#[derive(Debug)]
pub(crate) struct Guarded<W> {
    inner: W,
    fault: IoFault,
    pos: u64,
    end: u64,
}

impl<W> Guarded<W> {
    pub(crate) fn new(inner: W) -> Self {
        Self {
            inner,
            fault: IoFault::default(),
            pos: 0,
            end: 0,
        }
    }

    pub(crate) fn fault(&self) -> &IoFault {
        &self.fault
    }

    pub(crate) fn into_inner(self) -> W {
        self.inner
    }

    fn advance(&mut self, n: usize) {
        self.pos += n as u64;
        self.end = self.end.max(self.pos);
    }
}

impl<W: Write> Write for Guarded<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if !self.fault.failed() {
            loop {
                match self.inner.write(buf) {
                    // An output that takes nothing more (a full fixed-size buffer) is an
                    // error, not a silently truncated file.
                    Ok(0) if !buf.is_empty() => {
                        self.fault.record(&std::io::Error::new(
                            std::io::ErrorKind::WriteZero,
                            "the output accepts no more bytes",
                        ));
                        break;
                    }
                    Ok(n) => {
                        self.advance(n);
                        return Ok(n);
                    }
                    Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                    Err(e) => {
                        self.fault.record(&e);
                        break;
                    }
                }
            }
        }
        self.advance(buf.len());
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        if !self.fault.failed() {
            if let Err(e) = self.inner.flush() {
                self.fault.record(&e);
            }
        }
        Ok(())
    }
}

impl<W: Seek> Seek for Guarded<W> {
    fn seek(&mut self, to: SeekFrom) -> std::io::Result<u64> {
        if !self.fault.failed() {
            match self.inner.seek(to) {
                Ok(p) => {
                    self.pos = p;
                    self.end = self.end.max(p);
                    return Ok(p);
                }
                Err(e) => self.fault.record(&e),
            }
        }
        let target = match to {
            SeekFrom::Start(p) => Some(p),
            SeekFrom::Current(d) => self.pos.checked_add_signed(d),
            SeekFrom::End(d) => self.end.checked_add_signed(d),
        };
        // A seek before the start is refused as the OS would; nothing is written any more.
        let p = target.ok_or_else(|| std::io::Error::from(std::io::ErrorKind::InvalidInput))?;
        self.pos = p;
        self.end = self.end.max(p);
        Ok(p)
    }
}
