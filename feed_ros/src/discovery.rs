//! How far the node looks for peers: ROS 2's `ROS_AUTOMATIC_DISCOVERY_RANGE` (and the deprecated
//! `ROS_LOCALHOST_ONLY`) and `ROS_STATIC_PEERS`, which ros2-client ignores by itself.
//!
//! Static peers get the participant's discovery announcements by unicast (a vendored RustDDS
//! patch, `DomainParticipantBuilder::with_static_peers`), beside multicast: two hosts on a
//! network that blocks multicast find each other when either names the other, as with rmw.
//!
//! `LOCALHOST` keeps the participant on the loopback interface: discovery goes to the localhost
//! peers, and user data is never multicast on a network interface. Besides keeping a bench setup
//! private, that is what makes a closed loop on one machine fast: with `SUBNET` RustDDS multicasts
//! samples for readers it has not confirmed on this host and sends acknowledgements to both the
//! LAN and loopback addresses, and a multicast send on a VM's network card is a trap to the
//! hypervisor.

use crate::error::StartError;
use std::net::{IpAddr, Ipv4Addr};

/// The discovery range in force.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// Every network interface (rmw's default).
    Subnet,
    /// The loopback interface only.
    Localhost,
}

impl DiscoveryRange {
    /// Reads `ROS_AUTOMATIC_DISCOVERY_RANGE`, then `ROS_LOCALHOST_ONLY`, as rcl does.
    pub fn from_env() -> Result<DiscoveryRange, StartError> {
        let var = |name: &str| std::env::var(name).ok().map(|v| v.trim().to_string()).filter(|v| !v.is_empty());
        Self::parse(var("ROS_AUTOMATIC_DISCOVERY_RANGE").as_deref(), var("ROS_LOCALHOST_ONLY").as_deref())
    }

    /// `range` and `localhost_only` are the variables' values (None = unset or empty).
    pub fn parse(range: Option<&str>, localhost_only: Option<&str>) -> Result<DiscoveryRange, StartError> {
        match range.map(str::to_ascii_uppercase).as_deref() {
            Some("SUBNET") => Ok(DiscoveryRange::Subnet),
            Some("LOCALHOST") => Ok(DiscoveryRange::Localhost),
            Some("SYSTEM_DEFAULT") | None => Ok(match localhost_only {
                Some("1") => DiscoveryRange::Localhost,
                _ => DiscoveryRange::Subnet,
            }),
            Some("OFF") => Err(StartError::Discovery(
                "ROS_AUTOMATIC_DISCOVERY_RANGE=OFF is not supported: RustDDS cannot run without discovery; \
                 use LOCALHOST to stay on this machine"
                    .into(),
            )),
            Some(_) => Err(StartError::Discovery(format!(
                "ROS_AUTOMATIC_DISCOVERY_RANGE='{}' is not valid: use SUBNET, LOCALHOST or SYSTEM_DEFAULT",
                range.unwrap_or_default()
            ))),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            DiscoveryRange::Subnet => "SUBNET",
            DiscoveryRange::Localhost => "LOCALHOST",
        }
    }

    /// The DomainParticipant for `domain_id` restricted to this range, announcing itself also to
    /// the hosts of `ROS_STATIC_PEERS` ([`static_peers_from_env`]).
    pub fn participant(self, domain_id: u16) -> Result<rustdds::DomainParticipant, StartError> {
        self.participant_with_peers(domain_id, &static_peers_from_env()?)
    }

    /// [`DiscoveryRange::participant`] with the static peers given.
    pub fn participant_with_peers(self, domain_id: u16, static_peers: &[IpAddr]) -> Result<rustdds::DomainParticipant, StartError> {
        let builder = rustdds::DomainParticipantBuilder::new(domain_id).with_static_peers(static_peers.iter().copied());
        let builder = match self {
            DiscoveryRange::Subnet => builder,
            DiscoveryRange::Localhost => builder.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]),
        };
        builder.build().map_err(|e| StartError::Dds(format!("participant: {e}")))
    }
}

/// `ROS_STATIC_PEERS` (ROS 2 Jazzy and later): unicast peers for discovery where multicast does
/// not go. Unset or empty: none.
pub fn static_peers_from_env() -> Result<Vec<IpAddr>, StartError> {
    match std::env::var("ROS_STATIC_PEERS") {
        Err(_) => Ok(vec![]),
        Ok(v) => parse_static_peers(&v).map_err(StartError::Discovery),
    }
}

/// Semicolon-separated IP addresses or host names, as rmw takes them (blanks around each and
/// empty entries are ignored); a name resolves to its first IPv4 address. RustDDS speaks UDPv4
/// only, so an IPv6 peer is refused with the reason.
pub fn parse_static_peers(value: &str) -> Result<Vec<IpAddr>, String> {
    use std::net::ToSocketAddrs;
    let mut peers = Vec::new();
    for entry in value.split(';').map(str::trim).filter(|e| !e.is_empty()) {
        let addr = match entry.parse::<IpAddr>() {
            Ok(a) => a,
            Err(_) => (entry, 0)
                .to_socket_addrs()
                .ok()
                .and_then(|mut addrs| addrs.find(|a| a.is_ipv4()))
                .map(|a| a.ip())
                .ok_or_else(|| format!("ROS_STATIC_PEERS: '{entry}' is neither an IPv4 address nor a host name that resolves to one"))?,
        };
        if addr.is_ipv6() {
            return Err(format!("ROS_STATIC_PEERS: '{entry}' is IPv6; RustDDS discovers over UDPv4 only"));
        }
        if !peers.contains(&addr) {
            peers.push(addr);
        }
    }
    Ok(peers)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unset_is_subnet_and_localhost_only_narrows_it() {
        assert_eq!(DiscoveryRange::parse(None, None).unwrap(), DiscoveryRange::Subnet);
        assert_eq!(DiscoveryRange::parse(None, Some("1")).unwrap(), DiscoveryRange::Localhost);
        assert_eq!(DiscoveryRange::parse(None, Some("0")).unwrap(), DiscoveryRange::Subnet);
        assert_eq!(DiscoveryRange::parse(Some("SYSTEM_DEFAULT"), Some("1")).unwrap(), DiscoveryRange::Localhost);
    }

    #[test]
    fn the_range_wins_over_localhost_only() {
        assert_eq!(DiscoveryRange::parse(Some("SUBNET"), Some("1")).unwrap(), DiscoveryRange::Subnet);
        assert_eq!(DiscoveryRange::parse(Some("localhost"), None).unwrap(), DiscoveryRange::Localhost);
    }

    #[test]
    fn static_peers_are_semicolon_separated_addresses_or_names() {
        let v4 = |s: &str| s.parse::<IpAddr>().unwrap();
        assert_eq!(parse_static_peers("").unwrap(), Vec::<IpAddr>::new());
        assert_eq!(parse_static_peers(" 10.0.0.2 ; ;10.0.0.3;10.0.0.2;").unwrap(), vec![v4("10.0.0.2"), v4("10.0.0.3")]);
        assert_eq!(parse_static_peers("localhost").unwrap(), vec![v4("127.0.0.1")]);
        assert!(parse_static_peers("::1").unwrap_err().contains("IPv6"));
    }

    #[test]
    fn off_and_unknown_values_are_refused_with_the_reason() {
        let off = DiscoveryRange::parse(Some("OFF"), None).unwrap_err();
        assert!(off.to_string().contains("not supported"), "{off}");
        assert_eq!(off.exit_code(), 2);
        let bad = DiscoveryRange::parse(Some("LAN"), None).unwrap_err();
        assert!(bad.to_string().contains("'LAN' is not valid"), "{bad}");
    }
}
