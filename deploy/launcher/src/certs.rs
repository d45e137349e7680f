//! The swarm's certificates (`swarm certs`, and `swarm run` for a local run): a CA made for the swarm and one
//! certificate per process identity (`launcher`, `sim`, `coordinator`, `agent-N`) issued by it, each with its
//! identity as common name, which the router's access-control list maps to what the process may do
//! (`convcao_process::security`). The launcher's certificate is also the router's server certificate, so it names
//! the router's hosts.
//!
//! Layout: `ca.pem`, `ca.key` (keep it on the host that issues certificates; no process reads it) and
//! `<name>.pem` / `<name>.key` per identity. Keys are ECDSA P-256, written readable by their owner only.

use anyhow::Context;
use convcao_process::security::Identity;
use rcgen::{
    BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair, KeyUsagePurpose,
};
use std::io::Write;
use std::path::Path;

/// Names every certificate of the router carries besides `hosts`.
const LOCAL_NAMES: [&str; 2] = ["127.0.0.1", "localhost"];

/// Makes a new CA in `dir` and issues a certificate for each of `identities`; the launcher's and the mesh
/// routers' name `hosts` (addresses or DNS names where a router listens) besides loopback. Refuses to overwrite a CA.
pub fn issue(dir: &Path, swarm: &str, identities: &[Identity], hosts: &[String]) -> anyhow::Result<()> {
    if dir.join("ca.pem").exists() {
        anyhow::bail!("{} already holds a CA (ca.pem): choose another directory", dir.display());
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let (ca_pem, ca) = make_ca(swarm)?;
    write(dir, "ca.pem", &ca_pem, false)?;
    write(dir, "ca.key", &ca.key().serialize_pem(), true)?;
    for &identity in identities {
        let mut names: Vec<String> = LOCAL_NAMES.iter().map(|s| s.to_string()).collect();
        if matches!(identity, Identity::Launcher | Identity::Router) {
            names.extend(hosts.iter().cloned());
        }
        let (cert, key) = make_leaf(&identity.common_name(), &names, &ca)?;
        let name = identity.common_name();
        write(dir, &format!("{name}.pem"), &cert, false)?;
        write(dir, &format!("{name}.key"), &key, true)?;
    }
    Ok(())
}

fn make_ca(swarm: &str) -> anyhow::Result<(String, Issuer<'static, KeyPair>)> {
    let mut params = CertificateParams::new(Vec::<String>::new())?;
    params.distinguished_name.push(DnType::CommonName, format!("convcao swarm CA ({swarm})"));
    params.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    params.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign, KeyUsagePurpose::DigitalSignature];
    let key = KeyPair::generate_for(&rcgen::PKCS_ECDSA_P256_SHA256)?;
    let pem = params.self_signed(&key)?.pem();
    Ok((pem, Issuer::new(params, key)))
}

fn make_leaf(common_name: &str, names: &[String], ca: &Issuer<'_, KeyPair>) -> anyhow::Result<(String, String)> {
    let mut params = CertificateParams::new(names.to_vec())?;
    params.distinguished_name.push(DnType::CommonName, common_name);
    params.is_ca = IsCa::ExplicitNoCa;
    params.key_usages = vec![KeyUsagePurpose::DigitalSignature];
    params.extended_key_usages = vec![ExtendedKeyUsagePurpose::ServerAuth, ExtendedKeyUsagePurpose::ClientAuth];
    params.use_authority_key_identifier_extension = true;
    let key = KeyPair::generate_for(&rcgen::PKCS_ECDSA_P256_SHA256)?;
    let cert = params.signed_by(&key, ca)?;
    Ok((cert.pem(), key.serialize_pem()))
}

fn write(dir: &Path, name: &str, text: &str, private: bool) -> anyhow::Result<()> {
    use std::os::unix::fs::OpenOptionsExt;
    let path = dir.join(name);
    let mut options = std::fs::OpenOptions::new();
    options.write(true).create_new(true).mode(if private { 0o600 } else { 0o644 });
    let mut file = options.open(&path).with_context(|| format!("cannot create {}", path.display()))?;
    file.write_all(text.as_bytes()).with_context(|| format!("cannot write {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn issues_a_ca_and_one_private_certificate_per_identity() {
        use std::os::unix::fs::PermissionsExt;
        let dir = std::env::temp_dir().join(format!("convcao-certs-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        issue(&dir, "t", &Identity::of_run(2), &["10.0.0.2".into()]).unwrap();
        for name in ["ca", "launcher", "sim", "coordinator", "agent-0", "agent-1"] {
            assert!(dir.join(format!("{name}.pem")).is_file(), "{name}.pem");
            let mode = std::fs::metadata(dir.join(format!("{name}.key"))).unwrap().permissions().mode();
            assert_eq!(mode & 0o077, 0, "{name}.key is readable by others");
        }
        assert!(issue(&dir, "t", &Identity::of_run(1), &[]).is_err(), "a CA is never overwritten");
        std::fs::remove_dir_all(&dir).ok();
    }
}
