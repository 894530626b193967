//! What `feedctl status` computes from the controller states it sampled (pure, no DDS).

use feed_msgs::msg::ControllerState;

/// Loop figures over one sample window of `feed/controller_state`.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopStats {
    /// Messages received in the window.
    pub messages: usize,
    /// Control cycles per second of stamp time: Δcycle / Δheader.stamp between the first and the
    /// last message (robust to messages this subscriber did not receive). `None` with < 2
    /// messages or no stamp progress.
    pub loop_rate_hz: Option<f64>,
    /// Median stamp period per cycle [s].
    pub period_s: Option<f64>,
    /// Cycles whose stamp came late: Σ max(0, round(Δstamp / period) − Δcycle) over consecutive
    /// messages, with the median period.
    pub missed_cycles: u64,
    /// Cycles the controller ran but this subscriber did not receive: Σ (Δcycle − 1).
    pub not_received: u64,
    /// Messages with `measurement_timed_out` set.
    pub measurement_timeouts: usize,
    /// Messages with `saturated` set.
    pub saturated: usize,
    pub latency_mean_s: f64,
    pub latency_max_s: f64,
    pub compute_max_s: f64,
    /// From the last message.
    pub controller: String,
    pub mrac_structure: String,
    pub last_cycle: u64,
    pub last_tracking_error_m: f64,
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    Some(v[v.len() / 2])
}

/// `None` if `states` is empty. `states` in arrival order.
pub fn loop_stats(states: &[ControllerState]) -> Option<LoopStats> {
    let last = states.last()?;
    let stamp = |s: &ControllerState| s.header.stamp.to_secs_f64();
    let mut periods = Vec::new();
    let mut not_received = 0;
    for w in states.windows(2) {
        let dc = w[1].cycle.saturating_sub(w[0].cycle);
        let dt = stamp(&w[1]) - stamp(&w[0]);
        not_received += dc.saturating_sub(1);
        if dc > 0 && dt > 0.0 {
            periods.push(dt / dc as f64);
        }
    }
    let period_s = median(periods);
    let mut missed_cycles = 0;
    if let Some(p) = period_s {
        for w in states.windows(2) {
            let dc = w[1].cycle.saturating_sub(w[0].cycle);
            let expected = ((stamp(&w[1]) - stamp(&w[0])) / p).round();
            if expected > dc as f64 {
                missed_cycles += (expected - dc as f64) as u64;
            }
        }
    }
    let first = &states[0];
    let (dc, dt) = (last.cycle.saturating_sub(first.cycle), stamp(last) - stamp(first));
    let loop_rate_hz = (dc > 0 && dt > 0.0).then(|| dc as f64 / dt);
    let lat: Vec<f64> = states.iter().map(|s| s.loop_latency).filter(|x| x.is_finite()).collect();
    Some(LoopStats {
        messages: states.len(),
        loop_rate_hz,
        period_s,
        missed_cycles,
        not_received,
        measurement_timeouts: states.iter().filter(|s| s.measurement_timed_out).count(),
        saturated: states.iter().filter(|s| s.saturated).count(),
        latency_mean_s: if lat.is_empty() { f64::NAN } else { lat.iter().sum::<f64>() / lat.len() as f64 },
        latency_max_s: lat.iter().cloned().fold(f64::NAN, f64::max),
        compute_max_s: states.iter().map(|s| s.compute_time).filter(|x| x.is_finite()).fold(f64::NAN, f64::max),
        controller: last.controller.clone(),
        mrac_structure: last.mrac_structure.clone(),
        last_cycle: last.cycle,
        last_tracking_error_m: last.tracking_error,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use feed_msgs::builtin_interfaces::Time;

    fn st(cycle: u64, t: f64, latency: f64) -> ControllerState {
        let mut s = ControllerState { cycle, loop_latency: latency, controller: "mrac".into(), ..Default::default() };
        s.header.stamp = Time::from_secs_f64(t);
        s
    }

    #[test]
    fn steady_loop() {
        let v: Vec<_> = (0..1000).map(|k| st(k, 10.0 + k as f64 * 1e-3, 1e-4)).collect();
        let s = loop_stats(&v).unwrap();
        assert!((s.loop_rate_hz.unwrap() - 1000.0).abs() < 1e-6, "{s:?}");
        assert_eq!((s.missed_cycles, s.not_received), (0, 0));
        assert!((s.latency_mean_s - 1e-4).abs() < 1e-12);
        assert_eq!(s.controller, "mrac");
    }

    #[test]
    fn late_cycles_and_unreceived_messages_are_told_apart() {
        // cycles 0..100 at 1 ms; then a 5 ms gap for one cycle (4 missed); then messages 120..
        // are received only every other cycle (not received, not missed).
        let mut v: Vec<_> = (0..100).map(|k| st(k, k as f64 * 1e-3, 0.0)).collect();
        let t0 = 99e-3 + 5e-3;
        v.push(st(100, t0, 0.0));
        for k in (102..200).step_by(2) {
            v.push(st(k, t0 + (k - 100) as f64 * 1e-3, 0.0));
        }
        let s = loop_stats(&v).unwrap();
        assert_eq!(s.missed_cycles, 4, "{s:?}");
        assert_eq!(s.not_received, 49);
        assert!(s.loop_rate_hz.unwrap() < 1000.0);
    }

    #[test]
    fn one_message_has_no_rate() {
        let s = loop_stats(&[st(5, 1.0, 2e-4)]).unwrap();
        assert_eq!(s.loop_rate_hz, None);
        assert!(loop_stats(&[]).is_none());
    }
}
