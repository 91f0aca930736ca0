//! Contacts by name: how the DRC's settings name a contact, and the
//! error that lists the names there are.

/// A contact name that is not among the controller's contacts.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("no contact named '{name}' (contacts: {})", known.join(", "))]
pub struct UnknownContact {
    /// The name given.
    pub name: String,
    /// The contacts there are, in measurement order.
    pub known: Vec<String>,
}

/// The measurement index of contact `name` in `contacts`.
pub(crate) fn find_contact(contacts: &[String], name: &str) -> Result<usize, UnknownContact> {
    contacts
        .iter()
        .position(|n| n == name)
        .ok_or_else(|| UnknownContact {
            name: name.to_string(),
            known: contacts.to_vec(),
        })
}
