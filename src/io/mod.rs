//! Files the command line reads and writes: numeric CSV, and rosbag2 MCAP bags (no DDS).

pub(crate) mod bag;
pub(crate) mod csv;
