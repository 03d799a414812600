//! The serial line on a pseudo-terminal: opening both ends and raw mode (through rustix's safe
//! API).

use std::fs::File;
use std::io;
use std::os::fd::AsFd;

use rustix::pty::{OpenptFlags, grantpt, openpt, ptsname, unlockpt};
use rustix::termios::{ControlModes, OptionalActions, tcgetattr, tcsetattr};

/// Puts a terminal in raw mode: bytes pass unchanged, no echo, no line editing.
pub fn make_raw(fd: impl AsFd) -> io::Result<()> {
    let mut termios = tcgetattr(&fd)?;
    termios.make_raw();
    tcsetattr(&fd, OptionalActions::Now, &termios)?;
    Ok(())
}

/// A new pseudo-terminal: the controlling side, the device path of the terminal side, and the
/// terminal side held open (so the controlling side reads no EIO while no client is attached),
/// already in raw mode.
pub fn open_pty() -> io::Result<(File, String, File)> {
    let master = openpt(OpenptFlags::RDWR | OpenptFlags::NOCTTY)?;
    grantpt(&master)?;
    unlockpt(&master)?;
    let name = ptsname(&master, Vec::new())?
        .into_string()
        .map_err(|_| io::Error::other("pty name is not UTF-8"))?;
    let slave = open_terminal(&name)?;
    make_raw(&slave)?;
    Ok((File::from(master), name, slave))
}

/// Makes reads and writes on `fd` (a line, either side of a pty) return at once instead of
/// waiting: a write that does not fit fails with [`io::ErrorKind::WouldBlock`].
pub fn set_nonblocking(fd: impl AsFd) -> io::Result<()> {
    use rustix::fs::{OFlags, fcntl_getfl, fcntl_setfl};
    fcntl_setfl(&fd, fcntl_getfl(&fd)? | OFlags::NONBLOCK)?;
    Ok(())
}

/// Opens a serial device (or the terminal side of a pty) for reading and writing, without
/// making it the controlling terminal, in raw mode at `baud` bit/s (8N1), and takes an exclusive
/// lock on it: one client at a time drives the actuator. A device another process holds fails
/// at once with [`io::ErrorKind::ResourceBusy`] ("in use"), before any byte is written.
///
/// The line is non-blocking: a write that does not fit (an actuator that stopped reading, a
/// stuck flow control) fails with [`io::ErrorKind::WouldBlock`] instead of stopping the
/// controller's loop, which must stay free to notice the silence and stop the trial. Reads
/// wait through [`crate::readiness::wait_readable`].
///
/// The lock is `flock(LOCK_EX | LOCK_NB)` on the device, as serial tools (minicom, picocom)
/// take it. `TIOCEXCL` is not used: it does not stop root (`CAP_SYS_ADMIN` opens anyway), and on
/// a pty that `rig-sim` keeps open it would outlive a client killed with `kill -9`, locking out
/// the next one. The kernel releases the `flock` with the last descriptor, however the client
/// ends.
pub fn open_serial(path: &str, baud: u32) -> io::Result<File> {
    let file = open_terminal(path)?;
    lock_exclusive(&file)?;
    set_nonblocking(&file)?;
    let mut termios = tcgetattr(&file)?;
    termios.make_raw();
    // 8N1, receiver on, no modem control lines.
    termios.control_modes.remove(ControlModes::CSTOPB);
    termios
        .control_modes
        .insert(ControlModes::CREAD | ControlModes::CLOCAL);
    termios.set_speed(baud)?;
    tcsetattr(&file, OptionalActions::Now, &termios)?;
    Ok(file)
}

fn open_terminal(path: &str) -> io::Result<File> {
    use std::os::unix::fs::OpenOptionsExt;
    std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .custom_flags(rustix::fs::OFlags::NOCTTY.bits() as i32)
        .open(path)
}

/// Takes the exclusive lock of [`open_serial`], or fails at once if another holds it.
fn lock_exclusive(file: &File) -> io::Result<()> {
    use rustix::fs::{FlockOperation, flock};
    match flock(file, FlockOperation::NonBlockingLockExclusive) {
        Ok(()) => Ok(()),
        Err(e) if e == rustix::io::Errno::WOULDBLOCK => Err(io::Error::new(
            io::ErrorKind::ResourceBusy,
            "in use: another client holds it (an exclusive lock); wait for that run to end or \
             stop it",
        )),
        Err(e) => Err(e.into()),
    }
}
