//! The tag table and tag images against the C AprilTag library itself (`apriltag-sys`): every
//! one of the 587 codes, and every tag image against `apriltag_to_image`, cell for cell.

use swarmcam_core::tag36h11;

/// The C family, created once and destroyed at the end.
struct Family(*mut apriltag_sys::apriltag_family_t);

impl Family {
    fn new() -> Self {
        // SAFETY: tag36h11_create returns a fully initialised family or aborts.
        Family(unsafe { apriltag_sys::tag36h11_create() })
    }
    fn get(&self) -> &apriltag_sys::apriltag_family_t {
        // SAFETY: the pointer is valid until drop.
        unsafe { &*self.0 }
    }
}

impl Drop for Family {
    fn drop(&mut self) {
        // SAFETY: created by tag36h11_create, destroyed once.
        unsafe { apriltag_sys::tag36h11_destroy(self.0) }
    }
}

#[test]
fn family_constants_match_the_c_library() {
    let f = Family::new();
    let fam = f.get();
    assert_eq!(fam.ncodes, tag36h11::NCODES);
    assert_eq!(fam.nbits as usize, tag36h11::NBITS);
    assert_eq!(fam.width_at_border as usize, tag36h11::WIDTH_AT_BORDER);
    assert_eq!(fam.total_width as usize, tag36h11::TOTAL_WIDTH);
    assert_eq!(fam.h, tag36h11::MIN_HAMMING);
    assert!(!fam.reversed_border);
}

#[test]
fn all_587_codes_match_the_c_library() {
    let f = Family::new();
    let fam = f.get();
    for id in 0..fam.ncodes {
        // SAFETY: codes has ncodes entries.
        let c = unsafe { *fam.codes.add(id as usize) };
        assert_eq!(tag36h11::code(id).unwrap(), c, "id {id}");
    }
}

#[test]
fn all_587_tag_images_match_apriltag_to_image() {
    let f = Family::new();
    let n = tag36h11::TOTAL_WIDTH;
    for id in 0..tag36h11::NCODES {
        // SAFETY: the family is valid and id < ncodes; the image is destroyed below.
        let im = unsafe { apriltag_sys::apriltag_to_image(f.0, id) };
        let img = unsafe { &*im };
        assert_eq!((img.width as usize, img.height as usize), (n, n));
        let ours = tag36h11::cells(id).unwrap();
        for y in 0..n {
            for x in 0..n {
                // SAFETY: inside width x height with the image's stride.
                let theirs = unsafe { *img.buf.add(y * img.stride as usize + x) };
                assert_eq!(ours[y * n + x], theirs, "id {id} cell ({x}, {y})");
            }
        }
        // SAFETY: allocated by apriltag_to_image.
        unsafe { apriltag_sys::image_u8_destroy(im) };
    }
}
