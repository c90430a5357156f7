"""Writes the compressed DICOM fixtures of crates/dicom/tests/fixtures/{jpegll,j2k}/ (checked by
crates/dicom/tests/dicom_codecs.rs, features `codecs` / `jpeg2000`).

A 8 x 6 x 3 CT written by pydicom 3.0.2 (not by jawcad): HU(i, j, k) = -1000 + 37 i + 101 j + 503 k,
signed 16-bit, slope 1, intercept 0, PixelSpacing 0.4 \\ 0.5 (rows, columns), IPP (-10, 20, 30 + 1.25 k),
IOP 1 0 0 0 1 0; then re-encoded by GDCM (python-gdcm 3.2.6) as JPEG lossless, first-order prediction
(1.2.840.10008.1.2.4.70) and JPEG 2000 lossless (1.2.840.10008.1.2.4.90).

usage: /work/peers-work/venv/bin/python tools/reference/dicom_jpeg_fixture.py crates/dicom/tests/fixtures
"""
import sys, os, tempfile
import numpy as np
import gdcm
from pydicom.dataset import Dataset, FileMetaDataset
from pydicom.uid import ExplicitVRLittleEndian, CTImageStorage

out = sys.argv[1]
src = tempfile.mkdtemp()
i, j = np.meshgrid(np.arange(8), np.arange(6))  # (rows=j, cols=i)
for k in range(3):
    meta = FileMetaDataset(); meta.MediaStorageSOPClassUID = CTImageStorage
    meta.MediaStorageSOPInstanceUID = f"2.25.{1000 + k}"; meta.TransferSyntaxUID = ExplicitVRLittleEndian
    ds = Dataset(); ds.file_meta = meta
    ds.SOPClassUID = CTImageStorage; ds.SOPInstanceUID = meta.MediaStorageSOPInstanceUID
    ds.Modality = "CT"; ds.PatientName = "PHANTOM^RAMP"; ds.PatientID = "PHANTOM"
    ds.StudyInstanceUID = "2.25.1"; ds.SeriesInstanceUID = "2.25.2"; ds.FrameOfReferenceUID = "2.25.3"
    ds.SeriesNumber = 1; ds.InstanceNumber = k + 1
    ds.ImagePositionPatient = [-10.0, 20.0, 30.0 + 1.25 * k]; ds.ImageOrientationPatient = [1, 0, 0, 0, 1, 0]
    ds.PixelSpacing = [0.4, 0.5]; ds.SliceThickness = 1.25
    ds.Rows, ds.Columns = 6, 8
    ds.SamplesPerPixel = 1; ds.PhotometricInterpretation = "MONOCHROME2"
    ds.BitsAllocated = 16; ds.BitsStored = 16; ds.HighBit = 15; ds.PixelRepresentation = 1
    ds.RescaleIntercept = 0; ds.RescaleSlope = 1
    ds.PixelData = (-1000 + 37 * i + 101 * j + 503 * k).astype("<i2").tobytes()
    ds.save_as(os.path.join(src, f"IM{k + 1:04d}.dcm"), enforce_file_format=True)
for uid, tag in [(gdcm.TransferSyntax.JPEGLosslessProcess14_1, "jpegll"), (gdcm.TransferSyntax.JPEG2000Lossless, "j2k")]:
    d = os.path.join(out, tag)
    os.makedirs(d, exist_ok=True)
    for k in range(3):
        f = os.path.join(src, f"IM{k + 1:04d}.dcm")
        r = gdcm.ImageReader(); r.SetFileName(f)
        assert r.Read(), f
        c = gdcm.ImageChangeTransferSyntax(); c.SetTransferSyntax(gdcm.TransferSyntax(uid)); c.SetInput(r.GetImage())
        assert c.Change(), f
        w = gdcm.ImageWriter(); w.SetFileName(os.path.join(d, os.path.basename(f)))
        w.SetFile(r.GetFile()); w.SetImage(c.GetOutput())
        assert w.Write(), f
print("ok")
