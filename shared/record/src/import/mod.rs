//! Other people's recordings into the dataset contract (beside `strapnav_io::import`, which
//! reads the formats that need no MCAP): ROS 2 bags.

pub mod cdr;
pub mod ros2;
