//! The swarm's certificates (`swarm certs`, and `swarm run` for a local run): a CA made for the swarm and one
//! certificate per process identity issued by it, each with the identity bound to its run as common name
//! (`agent-3@survey`, [`Identity::subject`]), which the router's access-control list maps to what the process may
//! do (`convcao_process::security`).
//!
//! - Only the router's certificates (`launcher`, `router`) are server certificates, and only they name hosts
//!   (loopback and the `hosts` given): every client checks that the router it reached is named for the address it
//!   dialled, so a member's certificate cannot serve as a router's. The others are client certificates only.
//! - Every certificate expires after `valid_days` ([`RUN_VALID_DAYS`] for `swarm run`, which makes fresh ones for
//!   each run; [`DEFAULT_VALID_DAYS`] for `swarm certs`).
//! - The CA's key never sits with the certificates: `swarm run` drops it once the run's certificates are issued;
//!   `swarm certs` writes it where it is told, outside the directory that the processes read.
//!
//! Layout: `ca.pem` and `<name>.pem` / `<name>.key` per identity. Keys are ECDSA P-256, written readable by their
//! owner only.

use anyhow::Context;
use convcao_process::security::Identity;
use rcgen::{
    BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair, KeyUsagePurpose,
};
use std::io::Write;
use std::path::Path;

/// Names every certificate of the router carries besides `hosts`.
const LOCAL_NAMES: [&str; 2] = ["127.0.0.1", "localhost"];
/// How long the certificates of one `swarm run` are valid, days.
pub const RUN_VALID_DAYS: u32 = 3;
/// How long the certificates of `swarm certs` are valid unless told, days.
pub const DEFAULT_VALID_DAYS: u32 = 30;
/// The longest validity `swarm certs` issues, days.
pub const MAX_VALID_DAYS: u32 = 3650;

/// The CA that issues.
#[derive(Debug, Clone, Copy)]
pub enum Ca<'a> {
    /// A new one, its key written to `key_out` (`None`: not kept).
    New { key_out: Option<&'a Path> },
    /// An earlier one (`swarm certs --ca-key`): more agents, or another run, under the same trust.
    Existing { pem: &'a Path, key: &'a Path },
}

/// What to issue: for which run, which router hosts, for how long, by which CA.
#[derive(Debug, Clone)]
pub struct Issue<'a> {
    /// The run's name (`[run] name`): bound into every certificate's common name.
    pub run: &'a str,
    pub identities: &'a [Identity],
    /// Addresses or DNS names where a router of the run listens, besides loopback.
    pub hosts: &'a [String],
    pub valid_days: u32,
    pub ca: Ca<'a>,
}

impl<'a> Issue<'a> {
    /// The certificates of one local run: loopback only, [`RUN_VALID_DAYS`], the CA's key dropped.
    pub fn for_run(run: &'a str, identities: &'a [Identity]) -> Self {
        Self { run, identities, hosts: &[], valid_days: RUN_VALID_DAYS, ca: Ca::New { key_out: None } }
    }
}

/// Writes the CA's certificate into `dir` (a new CA, or the one given) and issues a certificate for each identity.
/// Refuses to overwrite a CA, to put the CA's key inside `dir`, and a validity outside 1..=[`MAX_VALID_DAYS`].
pub fn issue(dir: &Path, what: &Issue<'_>) -> anyhow::Result<()> {
    convcao_proto::keys::RunName::new(what.run).context("the run's name")?;
    if !(1..=MAX_VALID_DAYS).contains(&what.valid_days) {
        anyhow::bail!("certificates must be valid 1 to {MAX_VALID_DAYS} days, not {}", what.valid_days);
    }
    if dir.join("ca.pem").exists() {
        anyhow::bail!("{} already holds a CA (ca.pem): choose another directory", dir.display());
    }
    let key_path = match what.ca {
        Ca::New { key_out } => key_out,
        Ca::Existing { key, .. } => Some(key),
    };
    if let Some(key) = key_path
        && key.parent().is_some_and(|p| same_dir(p, dir))
    {
        anyhow::bail!("the CA's key {} would sit beside the certificates every process reads", key.display());
    }
    let (ca_pem, ca) = match what.ca {
        Ca::New { .. } => make_ca(what.run, what.valid_days)?,
        Ca::Existing { pem, key } => load_ca(pem, key)?,
    };
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    write(dir, "ca.pem", &ca_pem, false)?;
    if let Ca::New { key_out: Some(path) } = what.ca {
        write_file(path, &ca.key().serialize_pem(), true)?;
    }
    for &identity in what.identities {
        let names: Vec<String> = if identity.is_router() {
            LOCAL_NAMES.iter().map(|s| s.to_string()).chain(what.hosts.iter().cloned()).collect()
        } else {
            Vec::new()
        };
        let (cert, key) = make_leaf(&identity.subject(what.run), identity.is_router(), &names, what.valid_days, &ca)?;
        let name = identity.common_name();
        write(dir, &format!("{name}.pem"), &cert, false)?;
        write(dir, &format!("{name}.key"), &key, true)?;
    }
    Ok(())
}

fn same_dir(a: &Path, b: &Path) -> bool {
    let canon = |p: &Path| std::fs::canonicalize(if p.as_os_str().is_empty() { Path::new(".") } else { p }).ok();
    a == b || canon(a).is_some_and(|a| canon(b).is_some_and(|b| a == b))
}

/// From an hour ago (clocks of the hosts differ) to `days` from now.
fn validity(params: &mut CertificateParams, days: u32) {
    let now = time::OffsetDateTime::now_utc();
    params.not_before = now - time::Duration::hours(1);
    params.not_after = now + time::Duration::days(i64::from(days));
}

fn make_ca(run: &str, days: u32) -> anyhow::Result<(String, Issuer<'static, KeyPair>)> {
    let mut params = CertificateParams::new(Vec::<String>::new())?;
    params.distinguished_name.push(DnType::CommonName, format!("convcao swarm CA ({run})"));
    params.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    params.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign, KeyUsagePurpose::DigitalSignature];
    validity(&mut params, days);
    let key = KeyPair::generate_for(&rcgen::PKCS_ECDSA_P256_SHA256)?;
    let pem = params.self_signed(&key)?.pem();
    Ok((pem, Issuer::new(params, key)))
}

fn load_ca(pem: &Path, key: &Path) -> anyhow::Result<(String, Issuer<'static, KeyPair>)> {
    let cert = std::fs::read_to_string(pem).with_context(|| format!("cannot read the CA {}", pem.display()))?;
    let key_pem =
        std::fs::read_to_string(key).with_context(|| format!("cannot read the CA's key {}", key.display()))?;
    let key = KeyPair::from_pem(&key_pem).with_context(|| format!("{} is not a private key", key.display()))?;
    let issuer = Issuer::from_ca_cert_pem(&cert, key)
        .with_context(|| format!("{} is not a CA certificate for that key", pem.display()))?;
    Ok((cert, issuer))
}

fn make_leaf(
    common_name: &str,
    server: bool,
    names: &[String],
    days: u32,
    ca: &Issuer<'_, KeyPair>,
) -> anyhow::Result<(String, String)> {
    let mut params = CertificateParams::new(names.to_vec())?;
    params.distinguished_name.push(DnType::CommonName, common_name);
    params.is_ca = IsCa::ExplicitNoCa;
    params.key_usages = vec![KeyUsagePurpose::DigitalSignature];
    // A router serves its clients and is a client of the other hosts' routers; a member is only a client.
    params.extended_key_usages = if server {
        vec![ExtendedKeyUsagePurpose::ServerAuth, ExtendedKeyUsagePurpose::ClientAuth]
    } else {
        vec![ExtendedKeyUsagePurpose::ClientAuth]
    };
    params.use_authority_key_identifier_extension = true;
    validity(&mut params, days);
    let key = KeyPair::generate_for(&rcgen::PKCS_ECDSA_P256_SHA256)?;
    let cert = params.signed_by(&key, ca)?;
    Ok((cert.pem(), key.serialize_pem()))
}

fn write(dir: &Path, name: &str, text: &str, private: bool) -> anyhow::Result<()> {
    write_file(&dir.join(name), text, private)
}

fn write_file(path: &Path, text: &str, private: bool) -> anyhow::Result<()> {
    use std::os::unix::fs::OpenOptionsExt;
    let mut options = std::fs::OpenOptions::new();
    options.write(true).create_new(true).mode(if private { 0o600 } else { 0o644 });
    let mut file = options.open(path).with_context(|| format!("cannot create {}", path.display()))?;
    file.write_all(text.as_bytes()).with_context(|| format!("cannot write {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("convcao-certs-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn issues_a_ca_and_one_private_certificate_per_identity_with_the_ca_key_elsewhere() {
        use std::os::unix::fs::PermissionsExt;
        let dir = scratch("issue");
        let key = dir.with_extension("ca.key");
        let _ = std::fs::remove_file(&key);
        let ids = Identity::of_run(2);
        let hosts = ["10.0.0.2".to_string()];
        let with_key =
            Issue { hosts: &hosts, valid_days: 5, ca: Ca::New { key_out: Some(&key) }, ..Issue::for_run("t", &ids) };
        issue(&dir, &with_key).unwrap();
        for name in ["ca", "launcher", "sim", "coordinator", "agent-0", "agent-1"] {
            assert!(dir.join(format!("{name}.pem")).is_file(), "{name}.pem");
        }
        for name in ["launcher", "sim", "agent-1"] {
            let mode = std::fs::metadata(dir.join(format!("{name}.key"))).unwrap().permissions().mode();
            assert_eq!(mode & 0o077, 0, "{name}.key is readable by others");
        }
        assert!(!dir.join("ca.key").exists(), "the CA's key is not among the certificates");
        assert_eq!(std::fs::metadata(&key).unwrap().permissions().mode() & 0o077, 0);
        assert!(issue(&dir, &Issue::for_run("t", &ids)).is_err(), "a CA is never overwritten");
        let beside = dir.join("ca.key");
        let other = scratch("beside");
        let inside = Issue { ca: Ca::New { key_out: Some(&other.join("ca.key")) }, ..Issue::for_run("t", &ids) };
        assert!(issue(&other, &inside).unwrap_err().to_string().contains("beside the certificates"));
        assert!(!beside.exists());
        let forever = Issue { valid_days: MAX_VALID_DAYS + 1, ..Issue::for_run("t", &ids) };
        assert!(issue(&scratch("forever"), &forever).is_err());
        assert!(issue(&scratch("badname"), &Issue::for_run("a b", &ids)).is_err(), "not a run name");
        // The same CA issues another run's certificates.
        let more = scratch("more");
        let ca = Ca::Existing { pem: &dir.join("ca.pem"), key: &key };
        issue(&more, &Issue { ca, ..Issue::for_run("u", &[Identity::Agent(1)]) }).unwrap();
        assert_eq!(std::fs::read(more.join("ca.pem")).unwrap(), std::fs::read(dir.join("ca.pem")).unwrap());
        assert!(more.join("agent-1.pem").is_file());
        std::fs::remove_dir_all(&more).ok();
        for d in [&dir, &other] {
            std::fs::remove_dir_all(d).ok();
        }
        std::fs::remove_file(&key).ok();
    }

    #[test]
    fn only_the_routers_certificates_serve_and_name_hosts_and_all_expire() {
        let dir = scratch("roles");
        let ids = Identity::of_run(1);
        let hosts = ["10.0.0.2".to_string()];
        issue(&dir, &Issue { hosts: &hosts, valid_days: 7, ..Issue::for_run("survey", &ids) }).unwrap();
        let pems: Vec<(String, Vec<u8>)> =
            ["launcher", "router", "sim", "coordinator", "agent-0", "viewer", "recorder"]
                .iter()
                .map(|n| (n.to_string(), std::fs::read(dir.join(format!("{n}.pem"))).unwrap()))
                .collect();
        for (name, pem) in &pems {
            let (_, pem) = x509_parser::pem::parse_x509_pem(pem).unwrap();
            let cert = pem.parse_x509().unwrap();
            let cn: Vec<&str> = cert.subject().iter_common_name().filter_map(|c| c.as_str().ok()).collect();
            assert_eq!(cn, vec![format!("{name}@survey")], "the identity bound to the run");
            let eku = cert.extended_key_usage().unwrap().expect("an extended key usage").value;
            let sans = cert.subject_alternative_name().unwrap().map_or(0, |s| s.value.general_names.len());
            let router = name == "launcher" || name == "router";
            assert_eq!((eku.server_auth, eku.client_auth), (router, true), "{name}: serves only if a router");
            assert_eq!(sans, if router { 3 } else { 0 }, "{name}: loopback twice and the host, or no host at all");
            let v = cert.validity();
            assert_eq!((v.not_after - v.not_before).map(|d| d.whole_hours()), Some(7 * 24 + 1), "{name}");
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}
