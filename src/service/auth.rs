//! API keys, tenants and who is asking (docs/service.md, "Security model").
//!
//! A key is `rk_<id>_<secret>`: a public 12-hex-digit id and a 256-bit random secret (64 hex
//! digits). The database keeps the id, the tenant, the role, a random salt and
//! HMAC-SHA256(salt, secret); the key itself is printed once by `rotoropt keys create` and never
//! stored or logged. A request presents `Authorization: Bearer <key>`; the id finds the row and
//! the secret is checked by recomputing the HMAC and comparing in constant time
//! (`Mac::verify_slice`). A salted fast hash is enough for a 256-bit random secret: the slow
//! KDFs protect low-entropy passwords, and a key is not one.
//!
//! Webhook deliveries are signed with a per-tenant secret: the header
//! `X-Rotoropt-Signature: sha256=<hex HMAC-SHA256(secret, "<timestamp>.<body>")>` beside
//! `X-Rotoropt-Timestamp: <unix seconds>`.

use crate::service::db::KeyRow;
use hmac::{Hmac, KeyInit, Mac};
use rand::RngCore;
use sha2::Sha256;

type HmacSha256 = Hmac<Sha256>;

/// What a key may do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// Its own tenant's jobs.
    Member,
    /// Every tenant's jobs, the metrics and the audit trail.
    Admin,
}

impl Role {
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Member => "member",
            Role::Admin => "admin",
        }
    }
    pub fn parse(s: &str) -> Option<Role> {
        match s {
            "member" => Some(Role::Member),
            "admin" => Some(Role::Admin),
            _ => None,
        }
    }
}

/// An authenticated caller.
#[derive(Debug, Clone, PartialEq)]
pub struct Principal {
    pub key_id: String,
    pub tenant: String,
    pub role: Role,
}

impl Principal {
    pub fn is_admin(&self) -> bool {
        self.role == Role::Admin
    }
}

/// When requests need a key (`serve --auth`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AuthMode {
    /// Required when the bind address is not loopback, or as soon as any key exists.
    #[default]
    Auto,
    Required,
    Off,
}

impl std::str::FromStr for AuthMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "auto" => Ok(AuthMode::Auto),
            "required" => Ok(AuthMode::Required),
            "off" => Ok(AuthMode::Off),
            other => Err(format!("auth must be auto, required or off; got `{other}`")),
        }
    }
}

fn random_hex(bytes: usize) -> String {
    let mut b = vec![0u8; bytes];
    rand::rng().fill_bytes(&mut b);
    hex::encode(b)
}

fn digest(salt_hex: &str, secret: &str) -> Option<HmacSha256> {
    let salt = hex::decode(salt_hex).ok()?;
    let mut mac = HmacSha256::new_from_slice(&salt).ok()?;
    mac.update(secret.as_bytes());
    Some(mac)
}

/// A new key: the token to hand out once, and the row to store.
pub struct GeneratedKey {
    pub token: String,
    pub row: KeyRow,
}

/// Generate a key for `tenant` with `role`.
pub fn generate_key(tenant: &str, role: Role, now_ms: i64) -> GeneratedKey {
    let id = random_hex(6);
    let secret = random_hex(32);
    let salt = random_hex(16);
    let hash = digest(&salt, &secret)
        .map(|m| hex::encode(m.finalize().into_bytes()))
        .unwrap_or_default();
    GeneratedKey {
        token: format!("rk_{id}_{secret}"),
        row: KeyRow {
            id,
            tenant: tenant.to_string(),
            role: role.as_str().to_string(),
            salt,
            hash,
            created_at: now_ms,
            last_used_at: None,
            revoked_at: None,
        },
    }
}

/// Split a presented token into (id, secret); `None` if it is not shaped like a key.
pub fn parse_token(token: &str) -> Option<(&str, &str)> {
    let rest = token.strip_prefix("rk_")?;
    let (id, secret) = rest.split_once('_')?;
    let hexish = |s: &str, n: usize| s.len() == n && s.bytes().all(|b| b.is_ascii_hexdigit());
    (hexish(id, 12) && hexish(secret, 64)).then_some((id, secret))
}

/// Does `secret` match the stored row? Constant time in the secret.
pub fn verify(row: &KeyRow, secret: &str) -> bool {
    let Ok(expected) = hex::decode(&row.hash) else {
        return false;
    };
    digest(&row.salt, secret).is_some_and(|m| m.verify_slice(&expected).is_ok())
}

/// A new per-tenant webhook signing secret (hex).
pub fn new_webhook_secret() -> String {
    random_hex(32)
}

/// `sha256=<hex>` of HMAC-SHA256(secret, "<timestamp>.<body>").
pub fn sign(secret_hex: &str, timestamp: i64, body: &[u8]) -> String {
    let key = hex::decode(secret_hex).unwrap_or_default();
    let Ok(mut mac) = HmacSha256::new_from_slice(&key) else {
        return String::new();
    };
    mac.update(timestamp.to_string().as_bytes());
    mac.update(b".");
    mac.update(body);
    format!("sha256={}", hex::encode(mac.finalize().into_bytes()))
}

/// Tenant names: 1 to 64 of ASCII letters, digits, `-` and `_`.
pub fn valid_tenant_name(name: &str) -> bool {
    (1..=64).contains(&name.len())
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_key_verifies_and_nothing_else_does() {
        let k = generate_key("team-a", Role::Member, 0);
        let (id, secret) = parse_token(&k.token).unwrap();
        assert_eq!(id, k.row.id);
        assert!(verify(&k.row, secret));
        let mut wrong = secret.to_string();
        wrong.replace_range(0..1, if &secret[..1] == "0" { "1" } else { "0" });
        assert!(!verify(&k.row, &wrong));
        // The stored row does not contain the secret.
        assert!(!k.row.hash.contains(secret) && !k.row.salt.contains(secret));
        assert!(parse_token("rk_short_abc").is_none());
        assert!(parse_token("Bearer x").is_none());
    }

    /// RFC 4231 test case 2 (HMAC-SHA256, key "Jefe"), through the webhook signature's framing
    /// "<timestamp>.<body>" with the timestamp and body chosen to spell the test message.
    #[test]
    fn signatures_are_hmac_sha256() {
        let key = hex::encode(b"Jefe");
        // message = "0.what do ya want for nothing?" is not the RFC's; check the primitive on
        // the RFC vector first, then the framing.
        let mut mac = HmacSha256::new_from_slice(b"Jefe").unwrap();
        mac.update(b"what do ya want for nothing?");
        assert_eq!(
            hex::encode(mac.finalize().into_bytes()),
            "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843"
        );
        let mut framed = HmacSha256::new_from_slice(b"Jefe").unwrap();
        framed.update(b"17.body");
        let want = format!("sha256={}", hex::encode(framed.finalize().into_bytes()));
        assert_eq!(sign(&key, 17, b"body"), want);
    }
}
