//! Client drivers of the real devices over their wire protocols, implementing the controller's
//! hardware traits: [`NetFtSensor`] ([`vena_hal::ForceSensor`], RDT over UDP) and
//! [`LasAxis`] ([`vena_hal::FeedAxis`], LAS frames on a serial line), and the [`DeviceRig`] of both,
//! whose cycles start on the sensor's records; and the optional second channel, [`LcrMeter`]
//! ([`vena_hal::confirmation::ConfirmationSensor`], the tip's impedance over SCPI on TCP); and
//! the positioning stages, [`GrblStages`] ([`vena_hal::Positioner`], a Grbl / grblHAL controller
//! on a serial line).

mod device_url;
mod grbl;
mod las;
mod las_url;
mod lcr;
mod netft;
mod netft_url;
mod pace;

pub use grbl::{GrblStages, GrblStagesConfig};
pub use las::{LasAxis, LasAxisConfig};
pub use las_url::{LasUrlError, parse_las_url};
pub use lcr::{LcrCounters, LcrMeter, LcrMeterConfig};
pub use netft::{
    HTTP_BODY_LIMIT, Mounting, NetFtHttpError, NetFtSensor, fetch_calibration, http_get,
};
pub use netft_url::{NetFtUrl, NetFtUrlError, parse_netft_url};
pub use pace::{DeviceRig, Wake, wait_for_record};
